"""Figs 2-3: mean displacement fields (perpendicular and parallel force, dipole)
with a circle of radius lambda.

    python examples/02_mean_fields.py run_lam0.089.h5 [run_lam0.42.h5 ...] -o figs

One set of pictures per results file (the paper's Fig. 2a/b are two lambdas).
"""

import argparse
import os

import matplotlib

matplotlib.use("Agg")

from femnet.ensemble.analysis import Ensemble  # noqa: E402
from femnet.plot.ensemble import fig_mean_field  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("results", nargs="+")
    p.add_argument("-o", "--outdir", default=".")
    a = p.parse_args(argv)
    os.makedirs(a.outdir, exist_ok=True)
    for k, path in enumerate(a.results):
        e = Ensemble.load(path)
        tag = f"_{k}" if len(a.results) > 1 else ""
        for load, name in (("perp", "fig02_mean_field_perp"), ("par", "fig02b_mean_field_par"),
                           ("dipole", "fig03_mean_field_dipole")):
            print(fig_mean_field(e, os.path.join(a.outdir, f"{name}{tag}.png"), load=load))


if __name__ == "__main__":
    main()
