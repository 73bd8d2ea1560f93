"""Fig. 1: one network of an ensemble with log-calibrated displacement arrows.

    python examples/01_single_network.py run.h5 -o figs [--index 0] [--angle 90]

The network is regenerated from the file's parameters and master seed
(network ``index`` uses ``SeedSequence(seed, spawn_key=(index,))``).
"""

import argparse

import matplotlib

matplotlib.use("Agg")

from femnet.ensemble.analysis import Ensemble  # noqa: E402
from femnet.plot.ensemble import fig_single_network  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("results")
    p.add_argument("-o", "--outdir", default=".")
    p.add_argument("--index", type=int, default=0)
    p.add_argument("--angle", type=float, default=90.0, help="force angle from n, degrees")
    a = p.parse_args(argv)
    import os
    os.makedirs(a.outdir, exist_ok=True)
    print(fig_single_network(Ensemble.load(a.results), os.path.join(a.outdir, "fig01_single_network.png"),
                             index=a.index, angle=a.angle))


if __name__ == "__main__":
    main()
