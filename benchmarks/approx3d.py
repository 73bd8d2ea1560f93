"""Convergence of the approximations of the 3D random-rod model (docs/3d.md,
"Approximations of the 3D model"): the capture distance D, the tie crosslink's
rotation error, the periodic box size.

    python benchmarks/approx3d.py capture [--captures 0.2 0.1 0.05 0.025] [--n 3]
    python benchmarks/approx3d.py box [--boxes 2.2 2.6 3 3.5] [--n 4]
    python benchmarks/approx3d.py capture --quick      # seconds: two small rows

Networks: :func:`femnet.network.rods3d.make_rod_network` at L/l_c =
``--density`` with ``lambda/L = --lam`` (``l_b = l_c (l_c/lambda)^3`` from the
requested ``l_c``), tied crosslinks, seeds ``--seed + i``.  Each network
gives its bulk tensor (:func:`femnet.bulk.tensor.elastic_tensor`: G, K, nu
and the ratios to its own affine tensor) and, in part ``capture``, the
energy of a rigid rotation ``w`` of its nodes relative to that of the
simple shear ``gamma = 2 w`` whose rotation part it is,
``tr(R)/3 / (4 G)`` (:func:`femnet.bulk.tensor.tie_rotation_tensor`:
``relaxed`` minimised over the periodic fluctuations, ``rigid`` the rigid
motion itself; both 0 in the exact model).  Rows: mean +- standard error
over the networks with moduli; ``valid`` counts them of those drawn.
"""

import argparse
import time

import numpy as np

from femnet.bulk.ensemble import make_network
from femnet.bulk.moduli import moduli
from femnet.bulk.tensor import elastic_tensor, tie_rotation_tensor
from femnet.errors import FemnetError, IllConditionedError


def measure(L_over_lc, box, seed, lam, capture, solver, rotation):
    """One network: dict of its moduli ratios (and rotation errors), or None
    when it has none (no wrapping cluster, a failed check, floppy)."""
    l_c = 1.0 / L_over_lc
    t0 = time.perf_counter()
    try:
        net = make_network(L_over_lc, box, seed, 3, l_b=l_c * (l_c / lam) ** 3, capture=capture,
                           min_segment=1e-4)
        sol = elastic_tensor(net, solver=solver)
    except (FemnetError, IllConditionedError):
        return None
    if sol.status not in ("ok", "regularized"):
        return None
    m, ma = moduli(sol.C), moduli(sol.C_aff)
    out = dict(G_rel=m["G"] / ma["G"], K_rel=m["K"] / ma["K"], nu=m["nu"], G=m["G"],
               dofs=sol.n_dof, seconds=0.0)
    if rotation:
        for key, relax in (("rot_relaxed", True), ("rot_rigid", False)):
            R = tie_rotation_tensor(net, relax=relax, solver=solver)
            out[key] = np.trace(R) / 3.0 / (4.0 * m["G"])
    out["seconds"] = time.perf_counter() - t0
    return out


def fmt(x):
    x = np.asarray(x, float)
    if len(x) == 0:
        return "-"
    if len(x) == 1:
        return f"{x[0]:.4g}"
    return f"{x.mean():.4g} ± {x.std(ddof=1) / np.sqrt(len(x)):.2g}"


def table(label, values, rows, rotation, n):
    keys = ["G_rel", "K_rel", "nu"] + (["rot_relaxed", "rot_rigid"] if rotation else [])
    head = (f"| {label} | dofs | G/G_aff | K/K_aff | nu |"
            + (" rotation/shear relaxed | rotation/shear rigid |" if rotation else "")
            + " valid | s per network |")
    print(head + "\n|" + "---|" * (head.count("|") - 1), flush=True)
    for v in values:
        good = [r for r in rows[v] if r is not None]
        cols = [f"{np.mean([r['dofs'] for r in good]):.3g}" if good else "-"]
        cols += [fmt([r[k] for r in good]) for k in keys]
        cols += [f"{len(good)}/{n}", f"{np.mean([r['seconds'] for r in good]):.0f}" if good else "-"]
        print(f"| {v:g} | " + " | ".join(cols) + " |", flush=True)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("part", choices=["capture", "box"])
    p.add_argument("--n", type=int, default=3, help="networks per row")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--density", type=float, default=6.0, help="L/l_c")
    p.add_argument("--lam", type=float, default=0.1, help="lambda/L")
    p.add_argument("--box", type=float, default=2.2, help="box side (part capture)")
    p.add_argument("--captures", type=float, nargs="+", default=[0.2, 0.1, 0.05, 0.025],
                   help="capture distances D in units of l_c (part capture)")
    p.add_argument("--capture", type=float, default=0.2, help="D / l_c (part box)")
    p.add_argument("--boxes", type=float, nargs="+", default=[2.2, 2.6, 3.0, 3.5], help="part box")
    p.add_argument("--solver", default="auto", choices=["auto", "cholmod", "amg"])
    p.add_argument("--quick", action="store_true", help="two small rows, one network each")
    a = p.parse_args(argv)
    if a.quick:
        a.n, a.captures, a.boxes = 1, [0.2, 0.1], [2.2, 2.4]
    l_c = 1.0 / a.density
    t0 = time.time()
    if a.part == "capture":
        print(f"L/l_c = {a.density:g}, lambda/L = {a.lam:g}, box {a.box:g}^3, {a.n} networks "
              f"(seeds {a.seed}..), solver {a.solver}\n")
        rows = {c: [measure(a.density, a.box, a.seed + i, a.lam, c * l_c, a.solver, True)
                    for i in range(a.n)] for c in a.captures}
        table("D / l_c", a.captures, rows, True, a.n)
    else:
        print(f"L/l_c = {a.density:g}, lambda/L = {a.lam:g}, D = {a.capture:g} l_c, {a.n} networks "
              f"(seeds {a.seed}..), solver {a.solver}\n")
        rows = {W: [measure(a.density, W, a.seed + i, a.lam, a.capture * l_c, a.solver, False)
                    for i in range(a.n)] for W in a.boxes}
        table("W / L", a.boxes, rows, False, a.n)
    print(f"\n(total {time.time() - t0:.0f} s)")


if __name__ == "__main__":
    main()
