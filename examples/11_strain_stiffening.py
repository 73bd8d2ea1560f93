"""Strain stiffening of periodic Mikado networks under large simple shear.

For each density ``L/l_c`` and nonaffinity length ``lambda/L`` (the same
network geometries at every ``lambda``: seeds ``seed + i``), shears ``n``
periodic networks to ``--strain-max`` (:mod:`femnet.nonlinear.shear`) and plots,
with ensemble error bars (standard error of the mean):

* ``stiffening_modulus.png``  differential modulus K = d stress / d gamma over
  the linear G of the same networks, against gamma (log-log)
* ``stiffening_stress.png``   shear stress against gamma (log-log)
* ``stiffening_sfrac.png``    stretching fraction of the energy against gamma
* ``stiffening_normal.png``   normal stress sigma_yy over the shear stress

and writes ``stiffening.csv`` (one row per L/l_c, lambda/L, strain step; the
columns of ``femnet shear`` plus ``G0``, the onset strain ``gamma_0`` where K
first exceeds 2 G, and the counts).

    python examples/11_strain_stiffening.py -o out/stiff --n 4 --box 3 --steps 25
    python examples/11_strain_stiffening.py -o out/stiff --lc 15 --n 2 --box 2.2 --steps 12 --log-from 0.005
    python examples/11_strain_stiffening.py -o /tmp/t --lc 10 --lam 0.191 --n 1 --box 2.2 --steps 2   # tiny
    python examples/11_strain_stiffening.py -o out/all --from-csv out/a/stiffening.csv out/b/stiffening.csv

``--from-csv`` runs nothing: it plots (and joins into one ``stiffening.csv``) the
rows of earlier runs, e.g. one run per density made in parallel.
"""

import argparse
import os
import sys
import time


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--outdir", default="out/stiffening")
    p.add_argument("--lc", type=float, nargs="+", default=[20.0, 29.1],
                   help="L/l_c values (default 20 29.1)")
    p.add_argument("--lam", type=float, nargs="+", default=[0.089, 0.191, 0.412],
                   help="lambda/L values (default 0.089 0.191 0.412)")
    p.add_argument("--n", type=int, default=4, help="networks per point (default 4)")
    p.add_argument("--box", type=float, default=3.0, help="box side in units of L (default 3)")
    p.add_argument("--strain-max", type=float, default=0.5, dest="strain_max")
    p.add_argument("--steps", type=int, default=25)
    p.add_argument("--log-from", type=float, default=None, dest="log_from", metavar="GMIN",
                   help="geometric strain steps from GMIN to --strain-max (resolves the onset); "
                        "default: equal steps, as femnet shear")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--from-csv", nargs="+", default=None, dest="from_csv", metavar="CSV",
                   help="plot the stiffening.csv rows of earlier runs instead of running")
    p.add_argument("--segment-elements", default="auto", dest="segment_elements",
                   help="corotational elements per segment: an integer or auto (default; "
                        "docs/nonlinear.md)")
    args = p.parse_args(argv)
    seg = args.segment_elements if args.segment_elements == "auto" else int(args.segment_elements)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from femnet.nonlinear.shear import COLUMNS, shear_ensemble, strain_steps, summarize

    os.makedirs(args.outdir, exist_ok=True)
    strains = strain_steps(args.strain_max, args.steps, "linear" if args.log_from is None else "log",
                           args.log_from)
    curves, rows = {}, []
    t0 = time.perf_counter()
    for f in args.from_csv or []:
        for row in np.atleast_2d(np.loadtxt(f, delimiter=",", skiprows=1)):
            rows.append(list(row))
    for lc, lam in dict.fromkeys((r[0], r[1]) for r in rows):
        tab = np.array([r[2:2 + len(COLUMNS)] for r in rows if (r[0], r[1]) == (lc, lam)])
        curves[lc, lam] = (tab, tab[0, COLUMNS.index("modulus")])
    for lc in [] if args.from_csv else args.lc:
        for lam in args.lam:
            res = shear_ensemble(lc, [args.box, args.box], args.n, args.seed, strains,
                                 workers=args.workers, lam=lam, segment_elements=seg)
            s = summarize(res)
            for r in res:
                if not r.valid:
                    print(f"  seed {r.seed}: {r.status}: {r.reason}", file=sys.stderr, flush=True)
            tab = s["table"]
            G0 = tab[0, COLUMNS.index("modulus")]
            K = tab[:, COLUMNS.index("modulus")]
            above = np.nonzero(K > 2 * G0)[0]
            g0 = strains[above[0]] if len(above) else np.nan
            curves[lc, lam] = (tab, G0)
            for row in tab:
                rows.append([lc, lam, *row, G0, g0, s["n_valid"], s["n_total"]])
            print(f"L/l_c {lc:5.1f} lambda/L {lam:6.3f}: G {G0:.4g}, K(gamma_max)/G "
                  f"{K[-1] / G0:.3g}, onset (K > 2G) {g0:.3g}; {s['n_valid']}/{s['n_total']} networks "
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)
    head = ",".join(["L_over_lc", "lambda_over_L", *COLUMNS, "G0", "gamma_0", "n_valid", "n_total"])
    np.savetxt(os.path.join(args.outdir, "stiffening.csv"), np.array(rows, dtype=float), delimiter=",",
               header=head, comments="")

    def plot(name, ylabel, y_of, log=True):
        fig, ax = plt.subplots(figsize=(5.2, 4))
        for (lc, lam), (tab, G0) in curves.items():
            g = tab[1:, 0]
            y, err = y_of(tab, G0)
            ax.errorbar(g, y[1:], yerr=None if err is None else err[1:], marker="o", ms=3, capsize=2,
                        label=f"L/l_c={lc:g}, lambda/L={lam:g}")
        if log:
            ax.set_xscale("log")
            ax.set_yscale("log")
        ax.set_xlabel("shear strain gamma")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(args.outdir, name), dpi=130)
        plt.close(fig)

    i = COLUMNS.index
    plot("stiffening_modulus.png", "K / G (differential over linear modulus)",
         lambda t, G0: (t[:, i("modulus")] / G0, t[:, i("modulus_se")] / G0))
    plot("stiffening_stress.png", "shear stress",
         lambda t, G0: (t[:, i("stress")], t[:, i("stress_se")]))
    plot("stiffening_sfrac.png", "stretching fraction of the energy",
         lambda t, G0: (t[:, i("sfrac")], None), log=False)
    plot("stiffening_normal.png", "normal stress sigma_yy / shear stress",
         lambda t, G0: (t[:, i("normal_stress")] / np.where(t[:, i("stress")] != 0, t[:, i("stress")], np.nan),
                        None), log=False)
    print(f"wrote {args.outdir}/stiffening.csv and 4 figures")


if __name__ == "__main__":
    main()
