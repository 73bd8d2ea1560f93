"""femnet's Newton against L-BFGS and FIRE on the same shear energy (docs/performance.md,
"Newton against energy minimisers").

Shears one periodic network along a geometric strain grid with femnet's Newton,
then re-solves the steps ``--steps`` from the previous converged state with
Newton, scipy's L-BFGS-B and FIRE, all stopped at Newton's relative residual
1e-8 or capped at ``--max-seconds`` / ``--max-iter``
(:mod:`femnet.bench.minimisers`), and prints one row per step and method.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/minimisers.py --max-seconds 120
"""

import argparse
import json

import numpy as np

from femnet.bench.minimisers import GRID, NETWORK, STEPS, cantilever, compare_step, minimisers
from femnet.cli.bench import print_table


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--lc", type=float, default=NETWORK["L_over_lc"], help="L/l_c")
    p.add_argument("--lam", type=float, default=NETWORK["lam"], help="lambda/L")
    p.add_argument("--box", type=float, default=NETWORK["box"], help="box side / L (> 2)")
    p.add_argument("--seed", type=int, default=NETWORK["seed"])
    p.add_argument("--strain-max", type=float, default=GRID["strain_max"])
    p.add_argument("--grid-steps", type=int, default=GRID["steps"], help="geometric strain steps")
    p.add_argument("--log-from", type=float, default=GRID["log_from"], help="first strain")
    p.add_argument("--steps", type=int, nargs="+", default=list(STEPS),
                   help="grid steps compared (1-based)")
    p.add_argument("--max-seconds", type=float, default=120.0, help="CPU-seconds cap per minimiser and step")
    p.add_argument("--max-iter", type=int, default=None, help="iteration cap per minimiser and step")
    p.add_argument("--elastica", type=int, default=None, metavar="N",
                   help="instead: one load step of the clamped elastica of N elements "
                        "(femnet.bench.minimisers.cantilever), where every method converges")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    if a.elastica:
        fr = cantilever(a.elastica)
        rows = compare_step(fr, np.zeros(fr.n_dof), 1.0, max_iter=a.max_iter, max_seconds=a.max_seconds)
    else:
        rows = minimisers(steps=a.steps, max_seconds=a.max_seconds, max_iter=a.max_iter,
                          network=dict(L_over_lc=a.lc, lam=a.lam, box=a.box, seed=a.seed),
                          grid=dict(strain_max=a.strain_max, steps=a.grid_steps, log_from=a.log_from))
    if a.json:
        print(json.dumps(rows, indent=1, default=float))
    else:
        print_table("minimisers", rows)


if __name__ == "__main__":
    main()
