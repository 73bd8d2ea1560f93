"""Convergence of the approximations of the 3D random-rod model (docs/3d.md,
"Approximations of the 3D model"): the capture distance D, the tie crosslink's
rotation error, the periodic box size.

    python benchmarks/approx3d.py capture [--captures 0.2 0.1 0.05 0.025] [--n 3]
    python benchmarks/approx3d.py box [--boxes 2.2 2.6 3 3.5] [--n 4]
    python benchmarks/approx3d.py loops [--captures ...] [--n 2]
    python benchmarks/approx3d.py capture --quick      # seconds: two small rows

Networks: :func:`femnet.network.rods3d.make_rod_network` at L/l_c =
``--density`` with ``lambda/L = --lam`` (``l_b = l_c (l_c/lambda)^3`` from the
requested ``l_c``), tied crosslinks, seeds ``--seed + i``, the rod number
``--rod-count`` (``exact``, the generator's default, or ``uniform``, the
rod number before 2026-12-18).  Each network
gives its bulk tensor (:func:`femnet.bulk.tensor.elastic_tensor`: G, K, nu
and the ratios to its own affine tensor) and, in part ``capture``, the
energy of a rigid rotation ``w`` of its nodes relative to that of the
simple shear ``gamma = 2 w`` whose rotation part it is,
``tr(R)/3 / (4 G)`` (:func:`femnet.bulk.tensor.tie_rotation_tensor`:
``relaxed`` minimised over the periodic fluctuations, ``rigid`` the rigid
motion itself; both 0 in the exact model), the realized ``L/l_c``
(``L / Network3D.l_c``, before pruning) and crosslinks per rod (all
contacts of the deposited rods, twice their number over ``N``).  Rows: mean
+- standard error over the networks with moduli; ``valid`` counts them of
those drawn.

``--control poisson`` (diagnostic, part capture): every contact with a
closest point at a rod end is dropped and ``N`` is set from the face term
``(pi/2) L^2 D`` of the excluded volume alone, so that each rod carries
Poisson(nu(L/l_c)) crosslinks placed uniformly along it, the crosslink
statistics of the ``D -> 0`` limit at every ``D``; what still depends on
``D`` is the contact graph (part ``loops``).

Part ``loops``: the contact graph of the deposited rods (all contacts;
``--control poisson``: the face contacts only), triangles and 4-cycles per
rod (each counted on every rod of it), no moduli.
"""

import argparse
import time

import numpy as np

import contextlib

import scipy.sparse as sp

from femnet.bulk.ensemble import make_network
from femnet.bulk.moduli import moduli
from femnet.bulk.tensor import elastic_tensor, tie_rotation_tensor
from femnet.errors import FemnetError, IllConditionedError
from femnet.network import rods3d
from femnet.network.density import nu_from_L_over_lc
from femnet.network.disc import as_generator

_find_contacts, _rod_number = rods3d.find_contacts, rods3d.rod_number


def _face_contacts(rods, capture, pieces=None):
    """The contacts of :func:`rods3d.find_contacts` with both closest points interior."""
    con = _find_contacts(rods, capture, pieces)
    k = np.all(np.abs(con.s) < 0.5 * rods.L * (1 - 1e-12), axis=1)
    return rods3d.Contacts(con.pairs[k], con.s[k], con.dist[k], con.xy[k], con.gap[k])


def _face_rod_number(L_over_lc, box, L=1.0, capture=None, rod_count="exact"):
    """Rods giving Poisson(nu(L/l_c)) face contacts per rod."""
    n, D = _rod_number(L_over_lc, box, L, capture, rod_count)
    V = float(np.prod(rods3d.as_box3(box, L, D)))
    return 1 + int(round(nu_from_L_over_lc(L_over_lc) * V / (0.5 * np.pi * L * L * D))), D


@contextlib.contextmanager
def control(kind):
    """``kind="poisson"``: the generator with :func:`_face_contacts` and
    :func:`_face_rod_number` (module docstring); ``None``: unchanged."""
    if kind is None:
        yield
        return
    rods3d.find_contacts, rods3d.rod_number = _face_contacts, _face_rod_number
    try:
        yield
    finally:
        rods3d.find_contacts, rods3d.rod_number = _find_contacts, _rod_number


def deposited(L_over_lc, box, seed, capture, rod_count, kind=None):
    """The deposited rods of :func:`make_rod_network` for this seed and their contacts."""
    with control(kind):
        n, D = rods3d.rod_number(L_over_lc, box, 1.0, capture, rod_count)
        rods = rods3d.deposit_rods(n, rods3d.as_box3(box, 1.0, D), 1.0, as_generator(seed))
        return rods, rods3d.find_contacts(rods, D)


def measure(L_over_lc, box, seed, lam, capture, solver, rotation, rod_count="exact", kind=None):
    """One network: dict of its moduli ratios (and rotation errors, realized
    density), or None when it has none (no wrapping cluster, a failed check, floppy)."""
    l_c = 1.0 / L_over_lc
    t0 = time.perf_counter()
    try:
        with control(kind):
            net = make_network(L_over_lc, box, seed, 3, l_b=l_c * (l_c / lam) ** 3, capture=capture,
                               min_segment=1e-4, rod_count=rod_count)
        sol = elastic_tensor(net, solver=solver)
    except (FemnetError, IllConditionedError):
        return None
    if sol.status not in ("ok", "regularized"):
        return None
    m, ma = moduli(sol.C), moduli(sol.C_aff)
    out = dict(G_rel=m["G"] / ma["G"], K_rel=m["K"] / ma["K"], nu=m["nu"], G=m["G"],
               dofs=sol.n_dof, seconds=0.0, L_lc=1.0 / net.l_c)
    if rotation:
        for key, relax in (("rot_relaxed", True), ("rot_rigid", False)):
            R = tie_rotation_tensor(net, relax=relax, solver=solver)
            out[key] = np.trace(R) / 3.0 / (4.0 * m["G"])
    out["seconds"] = time.perf_counter() - t0
    if rotation:                       # after the timing: a second contact search
        rods, con = deposited(L_over_lc, box, seed, capture, rod_count, kind)
        out["xl_per_rod"] = 2.0 * len(con.pairs) / len(rods)
    return out


def fmt(x):
    x = np.asarray(x, float)
    if len(x) == 0:
        return "-"
    if len(x) == 1:
        return f"{x[0]:.4g}"
    return f"{x.mean():.4g} ± {x.std(ddof=1) / np.sqrt(len(x)):.2g}"


def table(label, values, rows, rotation, n):
    keys = ["G_rel", "K_rel", "nu"] + (["rot_relaxed", "rot_rigid", "L_lc", "xl_per_rod"] if rotation else [])
    head = (f"| {label} | dofs | G/G_aff | K/K_aff | nu |"
            + (" rotation/shear relaxed | rotation/shear rigid | realized L/l_c | crosslinks per rod |"
               if rotation else "")
            + " valid | s per network |")
    print(head + "\n|" + "---|" * (head.count("|") - 1), flush=True)
    for v in values:
        good = [r for r in rows[v] if r is not None]
        cols = [f"{np.mean([r['dofs'] for r in good]):.3g}" if good else "-"]
        cols += [fmt([r[k] for r in good]) for k in keys]
        cols += [f"{len(good)}/{n}", f"{np.mean([r['seconds'] for r in good]):.0f}" if good else "-"]
        print(f"| {v:g} | " + " | ".join(cols) + " |", flush=True)


def loops(L_over_lc, box, seed, capture, rod_count, kind):
    """(crosslinks, triangles, 4-cycles) per rod of the contact graph of one deposit."""
    rods, con = deposited(L_over_lc, box, seed, capture, rod_count, kind)
    n, p = len(rods), con.pairs
    A = sp.coo_matrix((np.ones(len(p)), (p[:, 0], p[:, 1])), shape=(n, n)).tocsr()
    A = A + A.T
    A2 = (A @ A).tocoo()
    tri = A2.tocsr().multiply(A).sum() / 6.0          # closed walks i-j-k-i over 6 orderings
    off = A2.row < A2.col
    w = A2.data[off]
    quad = (w * (w - 1) / 2.0).sum() / 2.0           # two common neighbours of a pair, each 4-cycle twice
    return 2.0 * len(p) / n, 3.0 * tri / n, 4.0 * quad / n


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("part", choices=["capture", "box", "loops"])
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
    p.add_argument("--rod-count", default="exact", choices=["exact", "uniform"],
                   help="rod number: exact (default) or uniform (before 2026-12-18)")
    p.add_argument("--control", default=None, choices=["poisson"],
                   help="diagnostic: Poisson-uniform crosslinks, end contacts dropped (part capture, loops)")
    p.add_argument("--quick", action="store_true", help="two small rows, one network each")
    a = p.parse_args(argv)
    if a.quick:
        a.n, a.captures, a.boxes = 1, [0.2, 0.1], [2.2, 2.4]
    l_c = 1.0 / a.density
    t0 = time.time()
    if a.part == "capture":
        print(f"L/l_c = {a.density:g}, lambda/L = {a.lam:g}, box {a.box:g}^3, {a.n} networks "
              f"(seeds {a.seed}..), solver {a.solver}, rod count {a.rod_count}"
              f"{', control ' + a.control if a.control else ''}\n")
        rows = {c: [measure(a.density, a.box, a.seed + i, a.lam, c * l_c, a.solver, True,
                            a.rod_count, a.control) for i in range(a.n)] for c in a.captures}
        table("D / l_c", a.captures, rows, True, a.n)
    elif a.part == "loops":
        print(f"L/l_c = {a.density:g}, box {a.box:g}^3, {a.n} deposits (seeds {a.seed}..), "
              f"rod count {a.rod_count}{', control ' + a.control if a.control else ''}\n")
        print("| D / l_c | rods | crosslinks per rod | triangles per rod | 4-cycles per rod |\n|---|---|---|---|---|")
        for c in a.captures:
            v = np.array([loops(a.density, a.box, a.seed + i, c * l_c, a.rod_count, a.control)
                          for i in range(a.n)])
            n = rods3d.rod_number(a.density, a.box, 1.0, c * l_c, a.rod_count)[0] if a.control is None else \
                _face_rod_number(a.density, a.box, 1.0, c * l_c)[0]
            print(f"| {c:g} | {n} | " + " | ".join(fmt(v[:, j]) for j in range(3)) + " |", flush=True)
    else:
        print(f"L/l_c = {a.density:g}, lambda/L = {a.lam:g}, D = {a.capture:g} l_c, {a.n} networks "
              f"(seeds {a.seed}..), solver {a.solver}\n")
        rows = {W: [measure(a.density, W, a.seed + i, a.lam, a.capture * l_c, a.solver, False, a.rod_count)
                    for i in range(a.n)] for W in a.boxes}
        table("W / L", a.boxes, rows, False, a.n)
    print(f"\n(total {time.time() - t0:.0f} s)")


if __name__ == "__main__":
    main()
