"""Where ``auto`` switches from ``node-amd`` to ``nd`` (and from ``amd`` to ``node-amd``).

For disc networks of several radii (L/l_c 29.1, lambda/L 0.191), the whole
direct solve of the three ensemble loads (``make_solver`` + ``solve``:
ordering, matrix, analysis, numeric factor, solves with probe and
certificates) with each ordering, the orderings interleaved network by
network in one process; medians, and CHOLMOD's flop count of each factor.

    python benchmarks/node_amd_threshold.py --radii 0.7 1 1.5 2 3 -n 8
"""

import argparse
import time

import numpy as np

from femnet.ensemble.runner import LOADS, make_network, make_params
from femnet.frame.response import compile_model, make_load
from femnet.solvers import make_solver


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--radii", type=float, nargs="+", default=[0.7, 1.0, 1.5, 2.0, 3.0])
    ap.add_argument("-n", type=int, default=8, help="networks per radius")
    ap.add_argument("--orderings", nargs="+", default=["amd", "node-amd", "nd"])
    args = ap.parse_args()
    print("| R/L | dofs | " + " | ".join(f"{o} ms" for o in args.orderings) + " | "
          + " | ".join(f"{o} Mflop" for o in args.orderings) + " |")
    print("|---" * (2 + 2 * len(args.orderings)) + "|")
    for R in args.radii:
        p = make_params(29.1, R, 0, lam=0.191)
        t = {o: [] for o in args.orderings}
        fl = {o: [] for o in args.orderings}
        dofs = []
        for i in range(args.n):
            net = make_network(p, i)
            fm = compile_model(net)
            K = fm.system
            B = np.asfortranarray(np.column_stack([make_load(net, fm.dofs, s, K).rhs
                                                   for s in LOADS]))
            dofs.append(K.n_dof)
            names = args.orderings if i % 2 == 0 else args.orderings[::-1]
            for o in names:
                t0 = time.perf_counter()
                S = make_solver(K, ("cholmod", {"ordering": o}))
                S.solve(B)
                t[o].append(time.perf_counter() - t0)
                fl[o].append(S.cholmod_factor.flops if S.cholmod_factor is not None else np.nan)
        print(f"| {R:g} | {int(np.median(dofs))} | "
              + " | ".join(f"{np.median(t[o]) * 1e3:.1f}" for o in args.orderings) + " | "
              + " | ".join(f"{np.median(fl[o]) / 1e6:.1f}" for o in args.orderings) + " |",
              flush=True)


if __name__ == "__main__":
    main()
