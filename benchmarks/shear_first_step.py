"""Where does the shear modulus leave the linear G? (docs/nonlinear.md, "The first step and the linear G")

Shears one ``femnet bulk`` network (:mod:`femnet.nonlinear.shear`, the shear
Newton options) along geometric strains from 1e-4 to ``--gamma`` and prints,
per step, the consistent-tangent modulus over the linear G, the secant
stress / strain over G, the stretching fraction, the number of segments
compressed past their Euler load ``pi^2 kappa / l0^2`` and the Newton
iterations (clipped-tangent ones in brackets).  Then: the central difference
of the stress at ``--gamma`` (+-1e-4) against the tangent, and path
independence (1, 10, 100 equal steps to ``--gamma`` against the geometric
path: state, energy, stress, modulus).

    python benchmarks/shear_first_step.py --lc 29.1 --box 3 --seed 1 --lam 0.191 --gamma 0.02
"""

import argparse
import time

import numpy as np

from femnet.bulk.ensemble import BULK_MIN_SEGMENT
from femnet.bulk.tensor import elastic_tensor
from femnet.network.periodic import make_periodic_network
from femnet.nonlinear.path import solve_path
from femnet.nonlinear.shear import SHEAR_OPTIONS, shear_frame, tangent_modulus


def measure(frame, area, G, gamma, st):
    """Per-area quantities of the converged state ``st`` at strain ``gamma`` (L = mu = 1)."""
    fe = frame.element_forces(st)
    stress = float(np.einsum("ei,ei->", fe, frame.d0)) / area
    K, _, _ = tangent_modulus(frame, st)
    s, b, _ = frame.energies(st)
    euler = np.pi ** 2 * frame.kappa / frame.l0 ** 2
    return dict(gamma=gamma, K_over_G=K / area / G, secant_over_G=stress / gamma / G, stress=stress,
                energy=float(s.sum() + b.sum()) / area, sfrac=float(s.sum() / (s.sum() + b.sum())),
                buckled=int(np.sum(-st.N > euler)))


def follow(frame, area, G, loads):
    """``(states x, measurements, PathResult, CPU seconds)`` along ``loads``."""
    xs, rows = [], []
    t = time.process_time()

    def cb(k, x, lam, st, tangent):
        xs.append(x.copy())
        rows.append(measure(frame, area, G, lam, st))
    res = solve_path(frame, loads, SHEAR_OPTIONS, callback=cb)
    for r, it, sh in zip(rows, res.path["path_iterations"], res.path["path_shifted"]):
        r.update(iterations=int(it), clipped=int(sh))
    return xs, rows, res, time.process_time() - t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lc", type=float, default=29.1, help="L/l_c (default 29.1)")
    ap.add_argument("--box", type=float, default=3.0, help="box side in L (default 3)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--lam", type=float, default=0.191, help="lambda/L (default 0.191)")
    ap.add_argument("--gamma", type=float, default=0.02, help="strain of the first step (default 0.02)")
    a = ap.parse_args(argv)
    net = make_periodic_network(a.lc, [a.box, a.box], a.seed, lam=a.lam, min_segment=BULK_MIN_SEGMENT)
    lin = elastic_tensor(net)
    G = lin.C[2, 2]
    frame, _ = shear_frame(net)
    area = a.box * a.box
    print(f"L/l_c {a.lc}, box {a.box}, seed {a.seed}, lambda/L {a.lam}: {frame.n_dof} dofs, "
          f"{len(frame.l0)} segments, G = {G:.6g}, stretching fraction {lin.sfrac[2]:.3f}")
    h = 1e-4
    loads = np.concatenate([np.geomspace(1e-4, a.gamma, 12)[:-1], [a.gamma - h, a.gamma, a.gamma + h]])
    xs, rows, res, cpu = follow(frame, area, G, loads)
    print(f"geometric path: {len(loads)} steps, {res.factorizations} factorizations, {cpu:.1f} s CPU")
    print("gamma K/G secant/G sfrac buckled iterations(clipped)")
    for r in rows:
        print(f"{r['gamma']:.4g} {r['K_over_G']:.4f} {r['secant_over_G']:.4f} {r['sfrac']:.3f} "
              f"{r['buckled']} {r['iterations']}({r['clipped']})")
    i = len(loads) - 2
    fd = (rows[i + 1]["stress"] - rows[i - 1]["stress"]) / (2 * h) / G
    print(f"at {a.gamma}: central difference of the stress {fd:.6g} G, consistent tangent "
          f"{rows[i]['K_over_G']:.6g} G")
    for n in (1, 10, 100):
        xn, rn, resn, cpu = follow(frame, area, G, np.arange(1, n + 1) * a.gamma / n)
        r = rn[-1]
        dx = np.linalg.norm(xn[-1] - xs[i]) / np.linalg.norm(xs[i])
        print(f"{n} equal steps ({resn.factorizations} factorizations, {cpu:.1f} s CPU): "
              f"||x - x_geometric||/||x|| {dx:.2e}, K/G {r['K_over_G']:.5f}, stress "
              f"{r['stress'] / rows[i]['stress'] - 1:+.2e}, energy "
              f"{r['energy'] / rows[i]['energy'] - 1:+.2e} relative, {r['buckled']} buckled")


if __name__ == "__main__":
    main()
