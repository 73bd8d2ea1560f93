"""Figs 4-16: mode amplitudes, decay lengths, energy density and stretching
fraction, overlaying all given results files (e.g. several L/l_c at fixed
lambda, several lambda, or several R), plus a text summary of decay lengths.

    python examples/03_modes_energy.py run_a.h5 run_b.h5 ... -o figs
"""

import argparse
import os

import matplotlib

matplotlib.use("Agg")

from femnet.ensemble.analysis import Ensemble  # noqa: E402
from femnet.plot.ensemble import all_figures  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("results", nargs="+")
    p.add_argument("-o", "--outdir", default=".")
    a = p.parse_args(argv)
    ens = [Ensemble.load(x) for x in a.results]
    for path in all_figures(ens, a.outdir, single=False):
        if "mean_field" not in path:
            print(path)
    with open(os.path.join(a.outdir, "decay_lengths.txt"), "w") as f:
        for e in ens:
            f.write(f"{e.path}: {e.label()}, {e.n_ok} networks\n")
            for name, d in e.decay_lengths().items():
                f.write(f"  {name:6s} xi/lambda = {d['xi_over_lambda']:.3f} ± "
                        f"{d['xi_over_lambda_se']:.3f} ({d['n_bins']} bins in "
                        f"[{d['r_min']:.3g}, {d['r_max']:.3g}])\n")
    print(os.path.join(a.outdir, "decay_lengths.txt"))


if __name__ == "__main__":
    main()
