"""Figs 15-16 of Head, Levine & MacKintosh 2005: bulk moduli of periodic networks.

For several L/l_c and lambda/L (same geometries at every lambda), measures the
full elastic tensor of each periodic network and plots, with ensemble error
bars (standard error of the mean):

* ``fig15_Y.png``      Y/Y_aff vs lambda/L (log-log), Fig. 15
* ``fig16_nu.png``     Poisson ratio nu vs lambda/L, Fig. 16 (lines 1/2 and 1/3)
* ``G_collapse.png``   G/G_aff vs lambda/L (the shear-modulus collapse)
* ``sfrac_shear.png``  stretching-energy fraction under shear vs lambda/L

and writes ``bulk_moduli.csv``.  Ratios are per network to the exact affine
tensor of that same network.

    python examples/05_bulk_moduli.py -o out/bulk --n 10 --box 3
    python examples/05_bulk_moduli.py -o /tmp/t --n 1 --lc 10 --lam 0.2 1 --box 2.5   # tiny
"""

import argparse
import os
import sys
import time


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--outdir", default="out/bulk")
    p.add_argument("--lc", type=float, nargs="+", default=[10.0, 20.0, 29.1],
                   help="L/l_c values (default 10 20 29.1)")
    p.add_argument("--lam", type=float, nargs="+",
                   default=[0.02, 0.05, 0.089, 0.191, 0.412, 1.0, 2.0],
                   help="lambda/L values")
    p.add_argument("--n", type=int, default=8, help="networks per L/l_c (default 8)")
    p.add_argument("--box", type=float, default=3.0, help="box side in units of L (default 3)")
    p.add_argument("--seed", type=int, default=1000)
    args = p.parse_args(argv)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from femnet.bulk import bulk_lambda_scan, summarize

    os.makedirs(args.outdir, exist_ok=True)
    keys = ["G_rel", "Y_rel", "nu", "nu_aff", "sfrac_shear"]
    rows = []
    t0 = time.perf_counter()
    for lc in args.lc:
        scan = bulk_lambda_scan(lc, args.box, args.n, args.seed, args.lam)
        for lam, res in scan.items():
            s = summarize(res)
            rows.append([lc, lam, s["n_valid"], s["n_total"]]
                        + [v for k in keys for v in (s["mean"][k], s["sem"][k])])
            print(f"L/l_c {lc:5.1f} lambda/L {lam:6.3f}: " + ", ".join(
                f"{k} {s['mean'][k]:.4g}+-{s['sem'][k]:.2g}" for k in keys)
                + f" ({s['n_valid']}/{s['n_total']})", flush=True)
    rows = np.array(rows, dtype=float)
    head = "L_over_lc,lambda_over_L,n_valid,n_total," + ",".join(f"{k},{k}_sem" for k in keys)
    np.savetxt(os.path.join(args.outdir, "bulk_moduli.csv"), rows, delimiter=",", header=head,
               comments="# box %g L, seeds %d.., %.1f s\n# " % (args.box, args.seed,
                                                              time.perf_counter() - t0),
               fmt="%.6g")

    def plot(col, name, ylabel, logy=False, lines=()):
        fig, ax = plt.subplots(figsize=(4.5, 3.5))
        for lc in args.lc:
            r = rows[rows[:, 0] == lc]
            j = 4 + 2 * keys.index(col)
            ax.errorbar(r[:, 1], r[:, j], yerr=np.nan_to_num(r[:, j + 1]), marker="o",
                        ms=4, capsize=2, label=f"L/l_c = {lc:g}")
        for y, lab in lines:
            ax.axhline(y, ls="--", lw=0.8, color="k")
            ax.text(ax.get_xlim()[0] if False else min(args.lam), y, lab, va="bottom", fontsize=8)
        ax.set_xscale("log")
        if logy:
            ax.set_yscale("log")
        ax.set_xlabel(r"$\lambda/L$")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(args.outdir, name), dpi=120)
        plt.close(fig)

    plot("Y_rel", "fig15_Y.png", r"$Y/Y_{\rm aff}$", logy=True)
    plot("nu", "fig16_nu.png", r"Poisson ratio $\nu$", lines=[(0.5, "1/2 (paper)"),
                                                          (1 / 3, "1/3 (affine)")])
    plot("G_rel", "G_collapse.png", r"$G/G_{\rm aff}$", logy=True)
    plot("sfrac_shear", "sfrac_shear.png", r"stretching fraction under shear")
    print(f"wrote {args.outdir}/ (fig15_Y.png fig16_nu.png G_collapse.png sfrac_shear.png "
          f"bulk_moduli.csv) in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
