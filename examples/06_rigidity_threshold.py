"""G/G_aff against L/l_c near the percolation (rigidity) threshold.

At fixed filament stiffness ``l_b/L`` (default 2e-4, i.e. lambda/L = 0.191 at
L/l_c = 29.1) scans the density: for each L/l_c, ``--n`` periodic networks;
counts those with a cluster wrapping the box in both directions and measures
G/G_aff (per network, exact affine tensor of the same network).  Writes
``threshold.csv`` and ``threshold.png`` (spanning fraction and G/G_aff, the
latter both over spanning networks and with non-spanning ones counted as 0)
and prints the L/l_c where the spanning fraction crosses 1/2.

    python examples/06_rigidity_threshold.py -o out/threshold --n 20 --box 4
    python examples/06_rigidity_threshold.py -o /tmp/t --n 2 --lc 5 8 --box 2.5   # tiny
"""

import argparse
import os
import sys
import time


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--outdir", default="out/threshold")
    p.add_argument("--lc", type=float, nargs="+",
                   default=[4.5, 5.0, 5.5, 6.0, 6.5, 7.0, 8.0, 10.0, 14.0, 20.0])
    p.add_argument("--l-b", type=float, default=2e-4, dest="l_b", help="bending length / L")
    p.add_argument("--n", type=int, default=16)
    p.add_argument("--box", type=float, default=4.0, help="box side in units of L (default 4)")
    p.add_argument("--seed", type=int, default=2000)
    args = p.parse_args(argv)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from femnet.bulk import bulk_ensemble, summarize

    os.makedirs(args.outdir, exist_ok=True)
    t0 = time.perf_counter()
    rows = []
    for lc in args.lc:
        res = bulk_ensemble(lc, args.box, args.n, args.seed, l_b=args.l_b)
        s = summarize(res)
        span = np.mean([r.status != "no-spanning-cluster" for r in res])
        g = np.array([r.values["G"] / r.values["G_aff"] if r.valid else 0.0 for r in res])
        rows.append([lc, span, s["mean"]["G_rel"], s["sem"]["G_rel"], g.mean(),
                     g.std(ddof=1) / np.sqrt(len(g)) if len(g) > 1 else np.nan,
                     s["mean"]["nu"], s["sem"]["nu"], s["n_valid"], len(res)])
        print(f"L/l_c {lc:5.2f}: spanning {span:.2f}, G/G_aff | spanning "
              f"{rows[-1][2]:.4g}+-{rows[-1][3]:.2g}, all {rows[-1][4]:.4g}+-{rows[-1][5]:.2g}, "
              f"nu {rows[-1][6]:.3g}", flush=True)
    rows = np.array(rows, dtype=float)
    np.savetxt(os.path.join(args.outdir, "threshold.csv"), rows, delimiter=",", fmt="%.6g",
               header="L_over_lc,spanning_fraction,G_rel_spanning,sem,G_rel_all,sem,nu,nu_sem,"
                      "n_valid,n_total",
               comments=f"# l_b/L {args.l_b:g}, box {args.box:g} L, seeds {args.seed}..\n# ")
    x, f = rows[:, 0], rows[:, 1]
    cross = np.nonzero((f[:-1] < 0.5) & (f[1:] >= 0.5))[0]
    xc = np.nan
    if len(cross):
        i = cross[0]
        xc = x[i] + (0.5 - f[i]) * (x[i + 1] - x[i]) / (f[i + 1] - f[i])
    print(f"spanning fraction crosses 1/2 at L/l_c = {xc:.3g} (box {args.box:g} L); "
          f"paper: 5.933")
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(4.5, 6), sharex=True)
    a1.plot(x, f, "o-")
    a1.axvline(5.933, ls="--", color="k", lw=0.8, label="5.933 (paper)")
    a1.set_ylabel("fraction spanning")
    a1.legend(fontsize=8)
    a2.errorbar(x, rows[:, 2], yerr=np.nan_to_num(rows[:, 3]), marker="o", capsize=2,
                label="spanning networks")
    a2.errorbar(x, rows[:, 4], yerr=np.nan_to_num(rows[:, 5]), marker="s", capsize=2,
                label="all (non-spanning = 0)")
    a2.axvline(5.933, ls="--", color="k", lw=0.8)
    a2.set_yscale("log")
    a2.set_xlabel(r"$L/l_c$")
    a2.set_ylabel(r"$G/G_{\rm aff}$")
    a2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(args.outdir, "threshold.png"), dpi=120)
    print(f"wrote {args.outdir}/threshold.png, threshold.csv in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
