"""3D bulk moduli of random rods: the bending-to-stretching crossover in lambda
and the rigidity threshold in L/l_c (docs/bulk.md, docs/3d.md "Bulk elasticity").

    python benchmarks/bulk3d_study.py --n 3 --box 2.3 --capture 0.03

Networks: :func:`femnet.network.rods3d.make_rod_network` (random rods, capture
crosslinks with translation ties, winding rank 3 kept), seeds ``seed + i``.
Part A: L/l_c = ``--density``, the same geometries at every lambda/L
(``l_b = l_c (l_c/lambda)^3`` from the requested ``l_c``).  Part B: fixed
bending length ``l_b`` (lambda/L = ``--lam-b`` at L/l_c = ``--density``) over
L/l_c.  Ratios per network to its own affine tensor; mean +- s.e.m. over the
networks with moduli; ``valid`` counts networks with moduli of those drawn.
"""

import argparse
import time

import numpy as np

from femnet.bulk.ensemble import bulk_ensemble, bulk_lambda_scan, summarize


def fmt(mean, sem):
    if not np.isfinite(mean):
        return "-"
    if np.isfinite(sem):
        return f"{mean:.3g} ± {sem:.2g}"
    return f"{mean:.3g}"


def row(res):
    s = summarize(res)
    m, e = s["mean"], s["sem"]
    return [fmt(m["G_rel"], e["G_rel"]), fmt(m["K_rel"], e["K_rel"]), fmt(m["nu"], e["nu"]),
            fmt(m["sfrac_shear"], e["sfrac_shear"]), fmt(m["twist_shear"], e["twist_shear"]),
            fmt(m["aniso"], e["aniso"]), f"{s['n_valid']}/{s['n_total']}" + others(s["status"])]


def others(status):
    bad = {k: v for k, v in sorted(status.items()) if k not in ("ok", "regularized")}
    return " (" + ", ".join(f"{k} {v}" for k, v in bad.items()) + ")" if bad else ""


HEAD = "| G/G_aff | K/K_aff | nu | sfrac_shear | twist_shear | aniso | valid |"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=3)
    p.add_argument("--seed", type=int, default=1000)
    p.add_argument("--box", type=float, default=2.3)
    p.add_argument("--capture", type=float, default=0.03, help="capture distance D (units of L)")
    p.add_argument("--density", type=float, default=8.0, help="L/l_c of part A")
    p.add_argument("--lams", type=float, nargs="+", default=[0.02, 0.05, 0.1, 0.2, 0.4])
    p.add_argument("--lam-b", type=float, default=0.1)
    p.add_argument("--densities", type=float, nargs="+", default=[3.5, 4.0, 5.0, 6.0, 8.0])
    p.add_argument("--skip-a", action="store_true", help="only part B")
    a = p.parse_args(argv)
    t0 = time.time()
    l_c = 1.0 / a.density
    if not a.skip_a:
        print(f"## A: L/l_c = {a.density:g}, box {a.box:g}, D = {a.capture:g} L, {a.n} networks\n")
        print("| lambda/L " + HEAD + "\n|" + "---|" * 8)
        scan = bulk_lambda_scan(a.density, a.box, a.n, a.seed, a.lams, dim=3, capture=a.capture)
        for lam, res in scan.items():
            print(f"| {lam:g} | " + " | ".join(row(res)) + " |")
        print(f"\n({time.time() - t0:.0f} s)\n")
    l_b = l_c * (l_c / a.lam_b) ** 3
    print(f"## B: fixed l_b = {l_b:.4g} L (lambda/L = {a.lam_b:g} at L/l_c = {a.density:g})\n")
    print("| L/l_c | spanning " + HEAD + "\n|" + "---|" * 9)
    for d in a.densities:
        res = bulk_ensemble(d, a.box, a.n, a.seed, dim=3, l_b=l_b, capture=a.capture)
        span = np.mean([r.status != "no-spanning-cluster" for r in res])
        print(f"| {d:g} | {span:.2f} | " + " | ".join(row(res)) + " |")
    print(f"\n(total {time.time() - t0:.0f} s)")


if __name__ == "__main__":
    main()
