"""``femnet ensemble``: run, resume or extend an ensemble into an HDF5 file."""

import sys

from femnet.cli.common import (accumulator_bytes, add_network_args, add_run_args, check_output,
                               check_run_args, guard_disc, network_kwargs, nonnegative_int,
                               parse_solver, seed_int)


def add_parser(sub):
    p = sub.add_parser(
        "ensemble", help="average the response of many random networks (resumable)",
        description="Solve the parallel and perpendicular point force and the motor dipole "
                    "on N random disc networks and accumulate mean fields, energy "
                    "densities and batch sums on a polar grid in the frame of n.  "
                    "Running the same command again resumes an interrupted run or extends "
                    "a finished one to a larger N.")
    add_network_args(p)
    p.add_argument("-n", "--networks", type=nonnegative_int, required=True, dest="n",
                   help="total number of networks (indices 0..N-1)")
    p.add_argument("--seed", type=seed_int, default=1, help="master seed (default 1)")
    p.add_argument("-o", "--output", required=True, help="results file (HDF5, e.g. run.h5)")
    add_run_args(p, "radial bins over (0, R] (new files; default 20)",
                 "Cartesian cells per side for mean-field maps (new files; default 24)")
    p.add_argument("--solver", default="cholmod", help="linear solver (default cholmod)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or messages")
    return p


def run(args):
    import os

    from femnet.ensemble.runner import make_params, run_ensemble
    from femnet.ensemble.store import DEFAULT_BATCHES

    check_output(args.output)
    check_run_args(args)
    parse_solver(args.solver, options=False)
    exists = os.path.exists(args.output)
    grid = {k: getattr(args, k) for k in ("nr", "nt", "nc", "n_batches")}
    defaults = dict(nr=20, nt=64, nc=24, n_batches=DEFAULT_BATCHES)
    if not exists:
        grid = {k: defaults[k] if v is None else v for k, v in grid.items()}
    _guard(args, {k: defaults[k] if v is None else v for k, v in grid.items()})
    kw = network_kwargs(args)
    params = make_params(kw.pop("L_over_lc"), kw.pop("R"), args.seed, solver=args.solver,
                         **grid, **kw)

    def log(msg):
        if not args.quiet:
            print(msg, file=sys.stderr)

    store = run_ensemble(args.output, args.n, params, workers=args.workers,
                         scheduler=args.scheduler, block=args.block,
                         flush_interval=args.flush_interval, progress=not args.quiet, log=log)
    fails = {k: v for k, v in store.failures.items() if v}
    log(f"{args.output}: {store.n_done} networks done, {store.n_ok} used"
        + (f", excluded {fails}" if fails else ""))
    return 0


def _guard(args, grid):
    """Memory of the accumulators plus one network per local worker, before anything runs."""
    import os

    acc = accumulator_bytes(grid)
    # with a scheduler the networks are solved elsewhere: only the accumulators are local
    copies = 0 if args.scheduler else (args.workers or os.cpu_count() or 1)
    what = (f"an ensemble of R = {args.R:g} L discs at L/l_c = {args.L_over_lc:g}"
            + (f" on {copies} workers" if copies > 1 else ""))
    guard_disc(args, solver=args.solver, copies=copies, extra_bytes=acc, what=what)
