"""``femnet active``: force pairs, cells and inclusions on ensembles of networks (resumable).

``femnet active --L-over-lc 29.1 --lambda-over-L 0.191 --R 1 -n 200 --seed 1 -o a.h5``
places on each of N disc networks (those of ``femnet ensemble`` with the same
seed; ``--box W``: the periodic boxes of ``femnet bulk``) a bond pair, a pair
across crosslinks, a random pair and an isotropic cell (``--kinds``; also
``inclusion``), contractile and extensile, solves them with one factorization
per network and records P, D, A = tr D / tr P, ``|dev D| / |dev P|``, the
principal-axis angle, the far-field decay exponent and the stretching
fraction at every force level (``--forces``, in units of kappa / l_c^2).
Levels beyond the linear regime (above 1e-3) make the run nonlinear: each load
and sign is followed through the levels by the geometrically nonlinear solve
(pairs following their nodes, continuation from level to level, segments refined
to the error estimate's ``--error-tol``, every point a stable equilibrium), and
the buckled segments are counted per level and radial shell.
Running the same command again resumes an interrupted run or extends it to a
larger N; the ensemble table goes to stdout (text, ``--csv`` or ``--json``),
and ``femnet modes FILE`` prints it again.  See docs/active.md.
"""

import sys

from femnet.cli.common import (add_network_args, check_memory, check_output, check_run_args,
                               network_kwargs, nonnegative_float, parse_solver, positive_float,
                               positive_int, seed_int)


#: the flags of the library's arguments (:meth:`femnet.errors.FemnetError.worded`)
FLAGS = {"levels": "argument --forces"}


def add_parser(sub):
    from femnet.active.study import DEFAULTS, LINEAR_FORCE_MAX, NONLINEAR
    from femnet.problem.active import KINDS
    p = sub.add_parser(
        "active", help="force pairs, cells and inclusions on many networks: A = tr D / tr P (resumable)",
        description="Place active loads (bond pairs, pairs across crosslinks, random pairs, "
                    "isotropic cells, inclusions) on N random networks, contractile and extensile, "
                    "and measure how their dipole P reaches the boundary (D, A = tr D / tr P, "
                    "deviatoric transmission, axis angle, decay exponent, stretching fraction).  "
                    "Running the same command again resumes or extends the file.  docs/active.md.")
    add_network_args(p, R=False)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--R", type=positive_float, default=None,
                   help="disc wall radius in units of L (default 1; the discs of femnet ensemble)")
    g.add_argument("--box", type=positive_float, default=None, metavar="W",
                   help="periodic square boxes of side W (> 2) in units of L instead of discs "
                        "(the networks of femnet bulk, seed SEED + i)")
    p.add_argument("-n", "--networks", type=positive_int, required=True, dest="n",
                   help="total number of networks (indices 0..N-1)")
    p.add_argument("--seed", type=seed_int, default=1, help="master seed (default 1)")
    p.add_argument("-o", "--output", required=True, help="results file (HDF5, e.g. active.h5)")
    p.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS[:4]),
                   help="load kinds (default: bond cross random cell)")
    p.add_argument("--forces", type=positive_float, nargs="+", default=[1e-4], metavar="F",
                   help=f"force levels in units of kappa/l_c^2 (default 1e-4); beyond the linear "
                        f"regime (F > {LINEAR_FORCE_MAX:g}) the levels, increasing, are one nonlinear "
                        f"path per load and sign")
    p.add_argument("--path", choices=("minimise", "track"), default=None,
                   help=f"nonlinear levels: track (stability tracked, the stable branch followed at "
                        f"bifurcations) or minimise (quasi-static minimisation, every point a minimum; "
                        f"faster, but it may find a buckled minimum before the path loses stability) "
                        f"(default {NONLINEAR['path']})")
    p.add_argument("--error-tol", type=positive_float, default=None, dest="error_tol",
                   help=f"nonlinear levels: tolerance of the error estimate (default "
                        f"{NONLINEAR['error_tol']:g})")
    p.add_argument("--segment-elements", default=None, dest="segment_elements", metavar="N|auto",
                   help="nonlinear levels: elements per segment, fixed, or auto (refined along the "
                        "path to --error-tol; the default)")
    p.add_argument("--place-radius", type=positive_float, default=None, dest="place_radius",
                   help=f"disc: load centres within this fraction of R of the centre (default "
                        f"{DEFAULTS['place_radius']:g})")
    p.add_argument("--span", type=positive_int, default=None,
                   help=f"segments a cross pair spans along its fibre (default {DEFAULTS['span']})")
    p.add_argument("--pair-length", type=positive_float, default=None, dest="pair_length",
                   help="length of a random pair in units of L (default l_c)")
    p.add_argument("--cell-pairs", type=positive_int, default=None, dest="cell_pairs",
                   help=f"force pairs of a cell (default {DEFAULTS['cell_pairs']})")
    p.add_argument("--cell-radius", type=positive_float, default=None, dest="cell_radius",
                   help=f"cell radius in units of L (default {DEFAULTS['cell_radius']:g})")
    p.add_argument("--inclusion-radius", type=positive_float, default=None, dest="inclusion_radius",
                   help=f"inclusion radius in units of L (default {DEFAULTS['inclusion_radius']:g})")
    p.add_argument("--window", type=positive_float, nargs=2, default=None, metavar=("RMIN", "RMAX"),
                   help="fit window of the decay exponent in units of L (default 0.15 R .. 0.6 R; "
                        "0.1 W .. 0.4 W in a box)")
    p.add_argument("--workers", type=positive_int, default=None,
                   help="local worker processes (default: all cores; 1 = in-process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask distributed scheduler, e.g. tcp://host:8786")
    p.add_argument("--block", type=positive_int, default=None,
                   help="networks per task (performance only; results do not depend on it)")
    p.add_argument("--flush-interval", type=nonnegative_float, default=5.0,
                   help="seconds between atomic saves (default 5)")
    p.add_argument("--solver", default="cholmod", help="linear solver (default cholmod)")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--csv", action="store_true", help="the table as comma-separated values")
    fmt.add_argument("--json", action="store_true", help="the table and the run as JSON")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or messages")
    return p


def run(args):
    import os

    from femnet.active.store import run_active
    from femnet.active.study import NONLINEAR_DOF_FACTOR, check_levels, is_nonlinear, make_active_params
    from femnet.errors import FemnetError
    from femnet.guard import box_dofs, disc_dofs

    check_output(args.output)
    check_run_args(args)
    parse_solver(args.solver, options=False)
    levels = check_levels(args.forces)
    segment_elements = args.segment_elements
    if segment_elements is not None and segment_elements != "auto":
        try:
            segment_elements = int(segment_elements)
        except ValueError:
            segment_elements = 0
        if segment_elements < 1:
            raise FemnetError(f"argument --segment-elements: expected a positive integer or auto, got "
                              f"{args.segment_elements!r}")
    if not is_nonlinear(levels) and (args.path or args.error_tol or segment_elements):
        raise FemnetError("--path, --error-tol and --segment-elements apply to force levels beyond the "
                          "linear regime (a --forces level above 1e-3)")
    if args.box is not None and not args.box > 2:
        raise FemnetError(f"argument --box: expected a side > 2 (in units of L), got {args.box:g}")
    if args.window is not None and not args.window[0] < args.window[1]:
        raise FemnetError(f"argument --window: expected RMIN < RMAX, got {args.window[0]:g} "
                          f">= {args.window[1]:g}")
    if args.place_radius is not None and args.box is not None:
        raise FemnetError("--place-radius applies to discs (without --box): loads in a box go anywhere")
    kw = network_kwargs(args)
    kw.pop("R", None)
    L = kw["L"]
    R = None if args.box is not None else (1.0 if args.R is None else args.R) * L
    box = None if args.box is None else args.box * L
    copies = 0 if args.scheduler else (args.workers or os.cpu_count() or 1)
    n_dof = disc_dofs(args.L_over_lc, R, L) if R is not None else box_dofs(args.L_over_lc, [box, box], L)
    if is_nonlinear(levels):            # the refined frame of the path (docs/active.md)
        n_dof *= NONLINEAR_DOF_FACTOR
    what = (f"a disc of R = {R / L:g} L" if R is not None else f"a periodic box {box / L:g} L") + \
        f" at L/l_c = {args.L_over_lc:g}" + (f" on {copies} workers" if copies > 1 else "")
    # each network solves 2 K + 3 columns with member results: the factor's estimate covers them
    check_memory(n_dof, solver=args.solver, copies=copies, what=what,
                 extra_bytes=8.0 * args.n * len(args.kinds) * 2 * len(args.forces) * 32)

    def length(v):
        return None if v is None else v * L
    placement = dict(place_radius=args.place_radius, span=args.span,
                     pair_length=length(args.pair_length), cell_pairs=args.cell_pairs,
                     cell_radius=length(args.cell_radius),
                     inclusion_radius=length(args.inclusion_radius),
                     window=None if args.window is None else [length(v) for v in args.window])
    params = make_active_params(kw.pop("L_over_lc"), args.seed, R=R, box=box, kinds=args.kinds,
                                levels=args.forces, solver=args.solver, path=args.path,
                                error_tol=args.error_tol, segment_elements=segment_elements,
                                **kw, **placement)

    def log(msg):
        if not args.quiet:
            print(msg, file=sys.stderr)

    store = run_active(args.output, args.n, params, workers=args.workers, scheduler=args.scheduler,
                       block=args.block, flush_interval=args.flush_interval,
                       progress=not args.quiet, log=log)
    fails = {k: v for k, v in store.failures.items() if v}
    log(f"{args.output}: {store.n_done} networks done, {store.n_ok} used"
        + (f", excluded {fails}" if fails else ""))
    return print_table(store, "csv" if args.csv else "json" if args.json else "text", sys.stdout)


def label(store):
    """One line describing a run: geometry, density, stiffness, networks."""
    from femnet.active.study import buckling_scale
    from femnet.ensemble.store import derived_constants
    p = store.params
    geo = f"disc R = {p['R'] / p['L']:g} L" if p["geometry"] == "disc" else \
        f"periodic box W = {p['box'] / p['L']:g} L"
    lam = derived_constants(dict(p, R=p["R"] or p["box"]))["lam"]
    fails = {k: v for k, v in store.failures.items() if v}
    return (f"{store.path}: {geo}, L/l_c = {p['L_over_lc']:g}, lambda/L = {lam / p['L']:.3g}, "
            f"kappa/l_c^2 = {buckling_scale(p):.4g}; {store.n_ok} of {store.n_done} networks"
            + (f" (excluded {fails})" if fails else ""))


def print_table(store, fmt, out):
    """The ensemble table of ``store`` as ``text``, ``csv`` or ``json`` on ``out``."""
    import json

    import numpy as np

    from femnet.active.store import COLUMNS
    from femnet.errors import FemnetError
    if store.n_ok == 0:
        raise FemnetError(f"{store.path} holds no successful network yet")
    table = store.summary()
    p = store.params

    def cell(row, c):
        v = row[COLUMNS.index(c)]
        if c == "kind":
            return p["kinds"][int(v)]
        if c == "sign":
            return p["signs"][int(v)]
        if c in ("n", "n_decay"):
            return str(int(v))
        return "nan" if not np.isfinite(v) else f"{v:.6g}"
    if fmt == "json":
        rows = [{c: (cell(r, c) if c in ("kind", "sign") else
                     (None if not np.isfinite(r[k]) else float(r[k])))
                 for k, c in enumerate(COLUMNS)} for r in table]
        sc = store.arrays()["scalars"]
        json.dump(dict(path=store.path, format="femnet-active", parameters=p, n_done=store.n_done,
                       n_ok=store.n_ok, failures=store.failures, columns=list(COLUMNS), rows=rows,
                       virial_error_max=_max(sc[:, 3]), betti_error_max=_max(sc[:, 4]),
                       paths_ended=path_ends(store)), out, indent=1)
        out.write("\n")
    elif fmt == "csv":
        out.write(f"# n_done={store.n_done}\n" + ",".join(COLUMNS) + "\n")
        for r in table:
            out.write(",".join(cell(r, c) for c in COLUMNS) + "\n")
    else:
        out.write(label(store) + "\n")
        nonlinear = p.get("solve") == "nonlinear"
        head = ("kind", "sign", "F l_c^2/kappa", "n", "A", "median A", "|dev D|/|dev P|",
                "angle (deg)", "decay exponent", "stretching", "F_buckle med | 1%") + \
            (("A_ref", "buckled", "beyond Euler") if nonlinear else ())
        out.write("  ".join(f"{h:>16}" for h in head) + "\n")
        for r in table:
            def pm(c):  # no error bar from fewer than two networks
                if r[COLUMNS.index("n")] < 2:
                    return cell(r, c)
                return f"{cell(r, c)} ± {float(cell(r, c + '_se')):.2g}"
            row = (cell(r, "kind"), cell(r, "sign"), cell(r, "level"), cell(r, "n"), pm("A"),
                   cell(r, "A_median"), pm("dev_ratio"), pm("angle_deg"), pm("decay_exponent"),
                   pm("sfrac"), f"{cell(r, 'F_buckle_median')} | {cell(r, 'F_buckle_p01')}")
            if nonlinear:
                row += (pm("A_ref"), pm("n_buckled"), pm("n_over_euler"))
            out.write("  ".join(f"{v:>16}" for v in row) + "\n")
        sc = store.arrays()["scalars"]
        out.write(f"± network-to-network standard errors (none from fewer than two networks); n: networks whose path reached the level; decay exponent of <|u|> over "
                  f"[{p['window'][0]:g}, {p['window'][1]:g}]; identities per network: virial "
                  f"{_max(sc[:, 3]):.1e}, Betti {_max(sc[:, 4]):.1e} of |P| (largest)\n")
        ends = path_ends(store)
        if ends:
            ok = np.array([x == "ok" for x in store.status])
            out.write(f"paths that ended before F = {p['levels'][-1]:g}: {sum(ends.values())} of "
                      f"{int(ok.sum()) * len(p['kinds']) * len(p['signs'])} ("
                      + "; ".join(f"{k}: {v}" for k, v in ends.items()) + ")\n")
    out.flush()
    return 0


def path_ends(store):
    """``{reason: count}`` of the paths of ``store``'s networks that ended before the top
    level, the reason cut before its numbers (``path_end`` up to " at", " between", " (" or ":")."""
    import re
    from collections import Counter
    ends = store.arrays()["path_end"].ravel()
    return dict(Counter(re.split(r" at | between | \(|:", str(e), maxsplit=1)[0] for e in ends if e))


def _max(col):
    import numpy as np
    col = col[np.isfinite(col)]
    return float(col.max()) if len(col) else float("nan")


def modes(args):
    """``femnet modes FILE`` on a ``femnet active`` file: its ensemble table."""
    from femnet.active.store import ActiveStore
    from femnet.cli.common import refuse_unused
    refuse_unused(args, "applies to ensemble files (a femnet active file has its decay exponents "
                  "fitted per network, over the run's --window)", True,
                  r_min="--r-min", r_max="--r-max")
    return print_table(ActiveStore.load(args.results), "csv" if args.csv else "json" if args.json
                       else "text", sys.stdout)


def plot(args):
    """``femnet plot FILE... -o DIR`` on ``femnet active`` files: their figures
    (:mod:`femnet.plot.active`), one path a line."""
    from femnet.active.store import ActiveStore
    from femnet.cli.common import refuse_unused
    from femnet.errors import FemnetError
    from femnet.plot.active import all_figures_active
    refuse_unused(args, "applies to ensemble files (Fig. 1)", True, no_single="--no-single")
    stores = [ActiveStore.load(p) for p in args.results]
    for s in stores:
        if s.n_ok == 0:
            raise FemnetError(f"{s.path} holds no successful network yet")
    for path in all_figures_active(stores, args.outdir):
        print(path)
    return 0
