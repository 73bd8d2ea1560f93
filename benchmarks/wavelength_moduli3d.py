"""Moduli of a 3D rod network at the box's wavelengths, and what they predict
for the point-force projection of ``femnet greens --dim 3`` (docs/3d.md,
"Why the far field is below the continuum's at lambda/L 0.1").

Network ``seed`` of ``femnet greens --dim 3`` is pruned to its rigid
backbone at ``--prune-lambda`` (the pruning is geometric; 0.2 is refused
less often than 0.1), then for each ``--lambda`` (same geometry,
``with_stiffness``) loaded by body forces of density ``e_f sin(k x_d)`` and
``cos`` (``k = 2 pi q / W``, q = 1, 2, 3, every wave axis d and force
component f), one factorization.  The amplitude of the response is fitted
with the soft spots (about 0.5 % of the nodes, residual above 8 MADs)
left out; ``G(k) = 1 / (A k^2)`` (transverse, f != d) and
``M(k)`` (longitudinal) are printed relative to ``elastic_tensor``'s G and
K + 4G/3.  Then the periodic continuum with those k-dependent moduli
(interpolated in k, held constant past q = 3, FFT on a 96^3 grid, Gaussian
width 0.04 L) is projected onto the plain periodic continuum in the shells
of docs/3d.md: the projection the network would show if it were that
dispersive continuum, beside the network's own point-force projections for
``--sources`` sources (parallel forces).

    PYTHONPATH=. python benchmarks/wavelength_moduli3d.py --L-over-lc 6 --box 2.2 --seed 2 \
        --lambda 0.1 0.2
"""

import argparse
import time

import numpy as np

from femnet.bulk.backbone import rigid_backbone
from femnet.bulk.moduli import moduli
from femnet.bulk.tensor import elastic_tensor, pin_one_per_cluster
from femnet.frame.assembly import element_system
from femnet.frame.dofs import make_dofs
from femnet.frame.nullspace import remove_spins
from femnet.greens.binning3d import continuum_columns
from femnet.greens.runner import greens3d_network, make_greens_params, source_blocks
from femnet.greens.sources import axes, draw_sources, perpendiculars
from femnet.network.periodic import minimum_image
from femnet.solvers import make_solver

EDGES = np.array([0.15, 0.3, 0.45, 0.6, 0.75, 0.9, 1.1])


def trimmed_amplitude(u, s, cut=8.0):
    """Least-squares amplitude of ``u`` on ``s``, nodes off by more than ``cut`` MADs left out."""
    keep = np.ones(len(u), bool)
    for _ in range(5):
        A = np.sum(u[keep] * s[keep]) / np.sum(s[keep] ** 2)
        res = np.abs(u - A * s)
        keep = res < cut * np.median(res[keep]) / 0.6745
    return A


def wave_moduli(bone, solver, qs=(1, 2, 3)):
    """{(q, 'T' or 'L'): list of moduli} from body-force columns, one factorization."""
    box = np.asarray(bone.box, float)
    W, X, N, V = box[0], bone.points, bone.n_nodes, np.prod(box)
    pnet = pin_one_per_cluster(bone)
    dofs, _ = remove_spins(pnet, make_dofs(pnet))
    fac = make_solver(element_system(pnet, dofs), (solver, {}))
    cols, B = [], []
    for q in qs:
        k = 2 * np.pi * q / W
        for d in range(3):
            for f in range(3):
                for ph in (np.sin, np.cos):
                    s = ph(k * X[:, d])
                    s = s - s.mean()
                    b = np.zeros(dofs.n_dof)
                    ok = dofs.trans[:, f] >= 0
                    b[dofs.trans[ok, f]] = s[ok] * V / N              # density amplitude 1
                    cols.append((q, k, "L" if d == f else "T", f, s))
                    B.append(b)
    Xs, _ = fac.solve(np.column_stack(B))
    out = {}
    for (q, k, kind, f, s), x in zip(cols, Xs.T):
        t = dofs.trans[:, f]
        u = np.where(t >= 0, x[np.maximum(t, 0)], 0.0)
        out.setdefault((q, kind), []).append(1.0 / (trimmed_amplitude(u - u.mean(), s) * k * k))
    return out


def dispersive_projection(W, G, M, kq, rT, rL, n=96, a=0.04):
    """Shell projections (EDGES) of the periodic continuum with transverse and
    longitudinal moduli ``G rT(k)``, ``M rL(k)`` (interpolated at ``kq``) onto
    the plain one (rT = rL = 1), force along z, on an n^3 grid."""
    k1 = 2 * np.pi * np.fft.fftfreq(n, d=W / n)
    KX, KY, KZ = np.meshgrid(k1, k1, k1, indexing="ij")
    k2 = KX ** 2 + KY ** 2 + KZ ** 2
    k = np.sqrt(k2)
    k2[0, 0, 0] = 1.0
    hat = [c / np.sqrt(k2) for c in (KX, KY, KZ)]
    g = np.exp(-0.5 * a * a * k2) / k2
    g[0, 0, 0] = 0.0
    x1 = (np.arange(n) * W / n + W / 2) % W - W / 2
    R = np.sqrt(sum(c ** 2 for c in np.meshgrid(x1, x1, x1, indexing="ij")))

    def field(fT, fL):
        T, L = g / (G * fT), g / (M * fL)
        return [np.real(np.fft.ifftn(((i == 2) - hat[i] * hat[2]) * T + hat[i] * hat[2] * L)) for i in range(3)]

    u = field(np.interp(k, kq, rT), np.interp(k, kq, rL))
    uc = field(1.0, 1.0)
    dot, nn = sum(p * q for p, q in zip(u, uc)), sum(q * q for q in uc)
    return [dot[(R > lo) & (R <= hi)].sum() / nn[(R > lo) & (R <= hi)].sum()
            for lo, hi in zip(EDGES[:-1], EDGES[1:])]


def point_projections(bone, solver, G, nu, n_sources, seed=5):
    """Shell projections (EDGES) of the network's parallel point-force fields on the continuum's."""
    box = np.asarray(bone.box, float)
    rng = np.random.default_rng(seed)
    nodes, fils = draw_sources(bone, rng, n_sources)
    perp = perpendiculars(axes(bone, fils), rng)
    num, den = np.zeros(len(EDGES) - 1), np.zeros(len(EDGES) - 1)
    for pnet, nd, fl, U, _, _ in source_blocks(bone, nodes, fils, solver, False, perp):
        S = len(nd)
        x = minimum_image(bone.points[None] - bone.points[nd][:, None], box)
        r = np.linalg.norm(x, axis=-1)
        u = U[:, :, :S].transpose(2, 0, 1)
        uc = continuum_columns(x, box, nu, G, axes(bone, fl))
        for j, (lo, hi) in enumerate(zip(EDGES[:-1], EDGES[1:])):
            s = (r > lo) & (r <= hi)
            num[j] += np.sum(u[s] * uc[s])
            den[j] += np.sum(uc[s] ** 2)
    return num / den


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--L-over-lc", type=float, default=6.0)
    p.add_argument("--box", type=float, default=2.2)
    p.add_argument("--seed", type=int, default=2)
    p.add_argument("--prune-lambda", type=float, default=0.2)
    p.add_argument("--lambda", dest="lams", type=float, nargs="+", default=[0.1, 0.2])
    p.add_argument("--sources", type=int, default=6)
    a = p.parse_args()
    params = make_greens_params(a.L_over_lc, a.box, 1, a.seed, lam=a.prune_lambda, dim=3)
    t0 = time.time()
    bone, rep = rigid_backbone(greens3d_network(params, 0), solver=params["solver"])
    print(f"{bone.n_nodes} backbone nodes; {rep.summary()} ({time.time() - t0:.0f} s)", flush=True)
    W, lc = float(bone.box[0]), bone.l_c
    kq = 2 * np.pi * np.arange(4) / W
    print("shells r/L:", " ".join(f"{lo:.2f}-{hi:.2f}" for lo, hi in zip(EDGES[:-1], EDGES[1:])))
    for lam in a.lams:
        net = bone.with_stiffness(lc * (lc / lam) ** 3)
        m = moduli(elastic_tensor(net, solver=(params["solver"], {})).C)
        G, M = m["G"], m["K"] + 4 * m["G"] / 3
        wm = wave_moduli(net, params["solver"])
        rT = [1.0] + [np.mean(wm[q, "T"]) / G for q in (1, 2, 3)]
        rL = [1.0] + [np.mean(wm[q, "L"]) / M for q in (1, 2, 3)]
        print(f"lambda/L {lam}: G {G:.3f}, nu {m['nu']:.3f}; G(k)/G at k W/2pi = 1, 2, 3:",
              " ".join(f"{v:.2f}" for v in rT[1:]), "; M(k)/M:", " ".join(f"{v:.2f}" for v in rL[1:]))
        pred = dispersive_projection(W, G, M, kq, rT, rL)
        meas = point_projections(net, params["solver"], G, m["nu"], a.sources)
        print("  projection, dispersive continuum:", " ".join(f"{v:.2f}" for v in pred))
        print(f"  projection, network ({a.sources} sources):", " ".join(f"{v:.2f}" for v in meas), flush=True)


if __name__ == "__main__":
    main()
