"""``femnet ensemble``: run, resume or extend an ensemble into an HDF5 file."""

import sys

from femnet.cli.common import add_network_args, network_kwargs


def add_parser(sub):
    p = sub.add_parser(
        "ensemble", help="average the response of many random networks (resumable)",
        description="Solve the parallel and perpendicular point force and the motor dipole "
                    "on N random disc networks and accumulate mean fields, energy "
                    "densities and batch sums on a polar grid in the frame of n.  "
                    "Running the same command again resumes an interrupted run or extends "
                    "a finished one to a larger N.")
    add_network_args(p)
    p.add_argument("-n", "--networks", type=int, required=True, dest="n",
                   help="total number of networks (indices 0..N-1)")
    p.add_argument("--seed", type=int, default=1, help="master seed (default 1)")
    p.add_argument("-o", "--output", required=True, help="results file (HDF5, e.g. run.h5)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: all cores; 1 = in-process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask distributed scheduler, e.g. tcp://host:8786")
    p.add_argument("--radial-bins", type=int, default=None, dest="nr",
                   help="radial bins over (0, R] (new files; default 20)")
    p.add_argument("--angular-bins", type=int, default=None, dest="nt",
                   help="angular bins over [0, 2 pi) (new files; default 64)")
    p.add_argument("--cart-bins", type=int, default=None, dest="nc",
                   help="Cartesian cells per side for mean-field maps (new files; default 24)")
    p.add_argument("--batches", type=int, default=None, dest="n_batches",
                   help="jackknife batches (new files; default 64)")
    p.add_argument("--block", type=int, default=None,
                   help="networks per task (performance only; results do not depend on it)")
    p.add_argument("--flush-interval", type=float, default=5.0,
                   help="seconds between atomic saves (default 5)")
    p.add_argument("--solver", default="cholmod", help="linear solver (default cholmod)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or messages")
    return p


def run(args):
    import os

    from femnet.ensemble.runner import make_params, run_ensemble
    from femnet.ensemble.store import DEFAULT_BATCHES
    from femnet.errors import FemnetError

    if args.n < 0:
        raise FemnetError(f"-n must be >= 0 (got {args.n})")
    if args.workers is not None and args.workers < 1:
        raise FemnetError(f"--workers must be >= 1 (got {args.workers})")
    if not args.flush_interval >= 0:
        raise FemnetError(f"--flush-interval must be >= 0 (got {args.flush_interval})")
    if args.block is not None and args.block < 1:
        raise FemnetError(f"--block must be >= 1 (got {args.block})")
    kw = network_kwargs(args)
    exists = os.path.exists(args.output)
    grid = {k: getattr(args, k) for k in ("nr", "nt", "nc", "n_batches")}
    if not exists:
        defaults = dict(nr=20, nt=64, nc=24, n_batches=DEFAULT_BATCHES)
        grid = {k: defaults[k] if v is None else v for k, v in grid.items()}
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
