"""``femnet greens``: the wall-free Green's function of periodic networks (resumable).

``femnet greens --L-over-lc 29.1 --lambda-over-L 0.191 --box 6 -n 100 --sources 64 --seed 1 -o g.h5``
factors N periodic networks once each and solves, for S source crosslinks per
network, the unit forces along and perpendicular to the source's axis n
(balanced by an even counter-force over all nodes, zero mean displacement)
and the motor dipole on n.  The results file has the layout of
``femnet ensemble``'s, so ``femnet modes g.h5 --csv`` and ``femnet plot``
read it unchanged (``# n_done=`` counts networks).  See docs/greens.md.

``--dim 3`` does the same for random rods in a cubic box (the networks of
``femnet bulk --dim 3 --seed s``), pruned to their rigid backbone, binned in
``(r, cos theta)`` shells beside the periodic continuum of every network's own
G and nu; ``femnet modes`` prints its shell table (docs/3d.md).
"""

import sys

from femnet.cli.common import (accumulator_bytes, add_network_args, add_run_args, check_output,
                               check_run_args,
                               network_kwargs, positive_float, positive_int, seed_int)


#: frame dofs per crosslink of a periodic network, to estimate its crosslinks from
#: :func:`femnet.guard.box_dofs` (2D: measured 3.9-4.6 from L/l_c 6.5 to 29.1; 3D: the estimate's own 9)
DOFS_PER_CROSSLINK = {2: 4.0, 3: 9.0}


def add_parser(sub):
    p = sub.add_parser(
        "greens", help="wall-free Green's function: many sources per periodic network (resumable)",
        description="Solve the parallel and perpendicular point force (with an even counter-force) "
                    "and the motor dipole at S source crosslinks of each of N periodic networks, "
                    "one factorization per network, and accumulate the responses in each source's "
                    "n-frame out to r = box/2 (minimum image) like femnet ensemble.  Running the "
                    "same command again resumes an interrupted run or extends it to a larger N.")
    add_network_args(p, R=False)
    p.add_argument("--box", type=positive_float, required=True, metavar="W",
                   help="periodic square box side in units of L (> 2; results binned out to W/2); "
                        "with --dim 3 the side of the cubic box (> 2 (1 + capture))")
    p.add_argument("--dim", type=int, choices=[2, 3], default=2,
                   help="2: sticks in a square box (default); 3: random rods in a cubic box, pruned to "
                        "their rigid backbone, the response in (r, cos theta) shells beside the periodic "
                        "continuum of each network's own G and nu (docs/3d.md)")
    p.add_argument("--capture", type=float, default=None, metavar="D",
                   help="--dim 3 only: capture distance of the rods' crosslinks in units of L "
                        "(default 0.05 l_c, as femnet bulk --dim 3)")
    p.add_argument("-n", "--networks", type=positive_int, required=True, dest="n",
                   help="total number of networks (indices 0..N-1; network i has seed SEED+i)")
    p.add_argument("--sources", type=positive_int, required=True, metavar="S",
                   help="source crosslinks per network (drawn without replacement)")
    p.add_argument("--seed", type=seed_int, default=1, help="master seed (default 1)")
    p.add_argument("--no-dipole", action="store_true",
                   help="skip the motor-dipole columns (dipole fields are then NaN)")
    p.add_argument("-o", "--output", required=True, help="results file (HDF5, e.g. g.h5)")
    add_run_args(p, "radial bins over (0, W/2] (new files; default 10 W/L, width L/20)",
                 "Cartesian cells per side over [-W/2, W/2]^2 (new files; default 24)",
                 "jackknife batches, network i in batch i %% B (new files; default 64)")
    p.add_argument("--solver", default=None,
                   help="direct solver: cholmod (cvxopt, default), cholespy (2x faster per network, "
                        "but leaks each factorization: 15-25 MB per network at --box 6), superlu")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or messages")
    return p


def run(args):
    import contextlib
    import os

    from femnet.ensemble.grid3d import SCALAR_FIELDS3
    from femnet.ensemble.store import DEFAULT_BATCHES
    from femnet.runs.store import FAIL_REASONS, lock_path
    from femnet.errors import FemnetError
    from femnet.greens.runner import backbone_failure, generation_failure, make_greens_params, run_greens
    from femnet.cli.common import check_memory
    from femnet.guard import box_dofs

    import math
    if args.dim == 2 and args.capture is not None:
        raise FemnetError("argument --capture: only with --dim 3 (2D sticks cross)")
    if args.dim == 3 and args.nc is not None:
        raise FemnetError("argument --cart-bins: 2D only (the 3D file has no Cartesian map)")
    if args.capture is not None and not (math.isfinite(args.capture) and 0 < args.capture < 1):
        raise FemnetError(f"argument --capture: expected a distance in (0, 1) (units of L), got {args.capture}")
    if not args.box > 2:
        raise FemnetError(f"argument --box: expected a side > 2 (in units of L), got {args.box:g}")
    check_output(args.output)
    check_run_args(args)
    kw = network_kwargs(args)
    box = args.box * args.L
    exists = os.path.exists(args.output)
    grid = {k: getattr(args, k) for k in ("nr", "nt", "nc", "n_batches")}
    defaults = dict(nr=None, nt=64 if args.dim == 2 else 16, nc=24 if args.dim == 2 else 1,
                    n_batches=DEFAULT_BATCHES)
    sized = {k: defaults[k] if v is None else v for k, v in grid.items()}
    sized["nr"] = sized["nr"] or round(10 * args.box)        # make_greens_params' default
    # per worker: one network's factor plus one column block of responses; the accumulators
    capture = None if args.capture is None else args.capture * args.L
    dofs = box_dofs(args.L_over_lc, (box,) * args.dim, args.L, capture)
    crosslinks = dofs / DOFS_PER_CROSSLINK[args.dim]
    if args.sources > 2 * crosslinks:          # sources are drawn among the crosslinks
        raise FemnetError(f"argument --sources: {args.sources} sources per network, but a network of "
                          f"--box {args.box:g} at --L-over-lc {args.L_over_lc:g} has about "
                          f"{crosslinks:.0f} crosslinks to draw them from (without replacement)")
    from femnet.solvers.memory import rods_fill
    check_memory(dofs, "cholmod", dim=args.dim,
                 fill=rods_fill(args.L_over_lc, *([] if capture is None else [capture * args.L_over_lc / args.L]))
                 if args.dim == 3 else 1.0,
                 copies=args.workers or os.cpu_count() or 1,
                 extra_bytes=accumulator_bytes(sized, args.dim),
                 what=f"femnet greens --box {args.box:g}",
                 ways=["fewer --workers", "a smaller --box or --L-over-lc", "coarser bins"])
    if not exists:
        grid = {k: defaults[k] if v is None else v for k, v in grid.items()}
    solver = args.solver
    params = make_greens_params(kw.pop("L_over_lc"), box, args.sources, args.seed,
                                dipole=not args.no_dipole, solver=solver, **grid, **kw,
                                **({} if args.dim == 2 else dict(dim=3, capture=capture)))
    if exists:   # grid entries left to the file
        for k in ("nr", "nt", "nc", "n_batches"):
            if getattr(args, k) is None:
                params[k] = None
        if args.solver is None:
            params["solver"] = None

    def log(msg):
        if not args.quiet:
            print(msg, file=sys.stderr)

    store = run_greens(args.output, args.n, params, workers=args.workers,
                       scheduler=args.scheduler, block=args.block,
                       flush_interval=args.flush_interval, progress=not args.quiet, log=log)
    fails = {k: v for k, v in store.failures.items() if v}
    # 2D: the scalars' `networks` column counts source samples; 3D: networks, beside `sources`
    samples = store.scalars[:, SCALAR_FIELDS3.index("sources") if store.problem == "greens3d" else 0]
    log(f"{args.output}: {store.n_done} networks done, {store.n_ok} used, "
        f"{int(samples.sum())} source samples"
        + (f", excluded {fails}" if fails else ""))
    if store.n_done and not store.n_ok:
        i, why = store.fail_index[0], FAIL_REASONS[store.fail_reason[0]]
        detail = generation_failure(store.params, i) if why == "generation" else None
        if why == "solve" and store.problem == "greens3d":
            detail = backbone_failure(store.params, i)
        if not exists:                  # a new file without one usable network is not kept
            for path in (os.path.realpath(args.output), lock_path(args.output)):
                with contextlib.suppress(OSError):
                    os.unlink(path)
        raise FemnetError(f"{args.output}: no network of {store.n_done} gave a response "
                          f"({', '.join(f'{k}: {v}' for k, v in fails.items())}); network {i}: "
                          f"{detail or why}")
    return 0
