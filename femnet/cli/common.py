"""Arguments shared by subcommands: network parameters, checked number types, output paths.

The ``type=`` functions below turn a command-line string into a checked
value or raise :class:`argparse.ArgumentTypeError`, which the parser reports
as one line ``femnet: error: argument --X: expected ..., got '...'``.
"""

import argparse
import math
import os

from femnet.errors import FemnetError
from femnet.io.inputs import special_file_kind

#: seeds are numpy SeedSequence entropy; the ensemble keeps them in an int64
SEED_MAX = 2 ** 63


def _number(text, kind):
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {kind}, got {text!r}") from None


def finite_float(text):
    """A finite real number."""
    v = _number(text, "a finite number")
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def positive_float(text):
    """A finite number > 0."""
    v = _number(text, "a positive number")
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {text!r}")
    return v


def nonnegative_float(text):
    """A finite number >= 0."""
    v = _number(text, "a number >= 0")
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return v


def nonzero_float(text):
    """A finite number other than 0."""
    v = finite_float(text)
    if v == 0:
        raise argparse.ArgumentTypeError(f"expected a finite non-zero number, got {text!r}")
    return v


def _integer(text, kind, lo, hi=None):
    s = text.strip()
    if not (s.isascii() and s.lstrip("-").isdigit()):   # no '1.0', '1e3', '1_000'
        raise argparse.ArgumentTypeError(f"expected {kind}, got {text!r}")
    v = int(s)
    if v < lo or (hi is not None and v >= hi):
        raise argparse.ArgumentTypeError(f"expected {kind}, got {text!r}")
    return v


def seed_int(text):
    """A random seed: an integer in ``[0, 2^63)``."""
    return _integer(text, "a non-negative integer seed below 2^63", 0, SEED_MAX)


def positive_int(text):
    """An integer >= 1 (below 2^63: counts are stored as int64)."""
    return _integer(text, "a positive integer below 2^63", 1, SEED_MAX)


def nonnegative_int(text):
    """An integer >= 0 (below 2^63)."""
    return _integer(text, "a non-negative integer below 2^63", 0, SEED_MAX)


def refuse_unused(args, why, unused, **options):
    """Refuse options given where they do not act: with ``unused`` true, the
    first of ``options`` (``dest="--flag"``) that is set (not None / False)
    raises ``FemnetError("--flag <why>")``, e.g. ``why = "needs --nonlinear"``."""
    if not unused:
        return
    for dest, flag in options.items():
        if getattr(args, dest) not in (None, False):
            raise FemnetError(f"{flag} {why}")


#: most elements per segment ``--segment-elements`` takes (8 already reaches 3e-5 of the
#: Euler load: docs/nonlinear.md)
MAX_SEGMENT_ELEMENTS = 64


def segment_elements(text):
    """``--segment-elements``: ``auto`` or an integer from 1 to :data:`MAX_SEGMENT_ELEMENTS`."""
    if text.strip() == "auto":
        return "auto"
    return _integer(text, f"'auto' or an integer from 1 to {MAX_SEGMENT_ELEMENTS}", 1,
                    MAX_SEGMENT_ELEMENTS + 1)


def add_segment_elements_arg(p):
    """``--segment-elements K|auto`` of the nonlinear commands."""
    p.add_argument("--segment-elements", type=segment_elements, default=None, dest="segment_elements",
                   metavar="K|auto",
                   help="corotational elements per segment between crosslinks (default auto: the "
                        "segments that can buckle are split, and in femnet shear the taut ones "
                        "refined along the path; docs/nonlinear.md)")


def check_output(path, option="-o", directory=False):
    """Refuse an output path before any work: its folder must exist and be writable.

    A file output must be a regular file or not exist yet: directories, FIFOs,
    devices and sockets are refused.  A symbolic link is followed (its target
    is what gets replaced, atomically, and the link stays); a link loop is
    refused.

    Parameters
    ----------
    path : str
        the file (or, with ``directory``, the folder) to be written.
    option : str
        the option that named it, for the message.
    directory : bool
        ``path`` is a folder to be created if missing (``femnet plot -o``).

    Raises
    ------
    FemnetError
        naming the option and what is wrong.
    """
    if path is None:
        return
    path = os.fspath(path)
    if not path:
        raise FemnetError(f"{option}: expected a file name, got an empty string")
    if os.path.isdir(path) and not directory:
        raise FemnetError(f"{option} {path}: is a directory, expected a file name")
    if directory and os.path.exists(path) and not os.path.isdir(path):
        raise FemnetError(f"{option} {path}: exists and is not a directory")
    if not directory:
        if path.endswith(("/", os.sep)):
            raise FemnetError(f"{option} {path}: ends with '/', expected a file name")
        kind = special_file_kind(path)
        if kind:
            raise FemnetError(f"{option} {path}: is a {kind}, expected a regular file")
    real = os.path.realpath(path)
    if os.path.islink(real):
        raise FemnetError(f"{option} {path}: is a symbolic link that loops")
    target = real if directory else os.path.dirname(real)
    parent = target
    while not os.path.exists(parent):   # the first existing ancestor
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise FemnetError(f"{option} {path}: {parent} is a file, not a directory")
    if parent != target and not directory:
        raise FemnetError(f"{option} {path}: directory {target} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise FemnetError(f"{option} {path}: directory {parent} is not writable")


def _same_file_key(path):
    """What identifies the file ``path`` names: device and inode when it exists
    (hard links and symlinks included), else its resolved path."""
    try:
        st = os.stat(path)
        return "inode", st.st_dev, st.st_ino
    except OSError:
        return "path", os.path.realpath(path)


def check_outputs(outputs, inputs=()):
    """:func:`check_output` for every output, then refuse an output that names
    one of the inputs or the same file as another output.

    Parameters
    ----------
    outputs : list of (option, path)
        the command's outputs (``path`` None: not asked for).
    inputs : list of (what, path)
        the files it reads, ``what`` naming them for the message (an option or
        an argument such as ``PROBLEM``).

    Raises
    ------
    FemnetError
        ``-o p.json: is the input PROBLEM (p.json): ...``.
    """
    outputs = [(opt, os.fspath(p)) for opt, p in outputs if p is not None]
    for opt, p in outputs:
        check_output(p, opt)
    seen = {_same_file_key(os.fspath(p)): ("the input", what, os.fspath(p))
            for what, p in inputs if p is not None}
    for opt, p in outputs:
        key = _same_file_key(p)
        if key in seen:
            role, what, other = seen[key]
            raise FemnetError(f"{opt} {p}: is {role} {what} ({other}); "
                              f"write the output to another file")
        seen[key] = ("also the output", opt, p)


def add_network_args(p, R=True):
    """``--L-over-lc``, ``--lambda-over-L`` | ``--l-b``, ``--L``, ``--R``, ``--min-segment``."""
    p.add_argument("--L-over-lc", type=finite_float, default=29.1, dest="L_over_lc",
                   help="density: filament length over mean crosslink spacing, > 3 (default 29.1)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--lambda-over-L", type=positive_float, dest="lambda_over_L",
                   help="nonaffinity length lambda/L, lambda = l_c (l_c/l_b)^(1/3) (default 0.191)")
    g.add_argument("--l-b", type=positive_float, dest="l_b",
                   help="bending length sqrt(kappa/mu), in the unit of L")
    p.add_argument("--L", type=positive_float, default=1.0, help="filament length (default 1)")
    if R:
        p.add_argument("--R", type=positive_float, default=1.0, help="wall radius (default 1 = L)")
    p.add_argument("--min-segment", type=nonnegative_float, default=None, dest="min_segment",
                   help="contract segments shorter than this fraction of l_c (default 1e-3)")


def check_density(args):
    """``--L-over-lc`` must be > 3 (l_c/L -> 1/3 as the density vanishes) and ``--L``
    in (1e-150, 1e150), so that areas ``L^2`` stay representable; named in the error."""
    from femnet.network.density import nu_from_L_over_lc
    if not args.L_over_lc > 3:
        raise FemnetError(f"argument --L-over-lc: expected a number > 3, got {args.L_over_lc:g}")
    try:
        nu_from_L_over_lc(args.L_over_lc)
    except ValueError:   # no root in the bracket: within ~1e-6 of the limit 3
        raise FemnetError(f"argument --L-over-lc: expected a number > 3 that a network can have "
                          f"(about 6 for rigidity), got {args.L_over_lc!r}") from None
    check_length(args)


def check_length(args):
    """``--L`` in (1e-150, 1e150), so that areas and volumes stay representable."""
    if not 1e-150 < args.L < 1e150:
        raise FemnetError(f"argument --L: expected a length in (1e-150, 1e150), got {args.L:g}")


def stiffness_kwargs(args):
    """``dict(l_b=...)`` or ``dict(lam=...)`` (lambda given in units of L), checked.

    The bending stiffness ``kappa = mu l_b^2`` that follows must be a positive
    finite number (an absurd ``--l-b`` or ``--lambda-over-L`` overflows it).
    """
    from femnet.network.density import stiffness
    check_density(args)
    if args.l_b is not None:
        kw, opt, value = {"l_b": args.l_b}, "--l-b", args.l_b
    else:
        lam_L = 0.191 if args.lambda_over_L is None else args.lambda_over_L
        kw, opt, value = {"lam": lam_L * args.L}, "--lambda-over-L", lam_L
    try:
        _, kappa, _ = stiffness(args.L / args.L_over_lc, L=args.L, **kw)
        ok = math.isfinite(kappa) and kappa > 0
    except (OverflowError, FemnetError):
        ok = False
    if not ok:
        raise FemnetError(f"argument {opt}: {value:g} at L/l_c = {args.L_over_lc:g} gives no "
                          f"finite positive bending stiffness kappa = mu l_b^2")
    return kw


def network_kwargs(args):
    kw = dict(L_over_lc=args.L_over_lc, L=args.L, **stiffness_kwargs(args))
    if getattr(args, "R", None) is not None:
        kw["R"] = args.R
    if args.min_segment is not None:
        kw["min_segment"] = args.min_segment
    return kw


#: the flags of the library arguments every command shares (the ways out of
#: :func:`femnet.guard.check_memory`); each command adds its own (its module's ``FLAGS``),
#: and :func:`femnet.cli.main` words the library's errors with them
#: (:meth:`femnet.errors.FemnetError.worded`)
FLAGS = {"workers": "--workers", "solver": "--solver", "scheduler": "--scheduler"}


def check_memory(*args, **kw):
    """:func:`femnet.guard.check_memory` (its ways out are worded as flags by
    :data:`FLAGS`)."""
    from femnet.guard import check_memory as check
    return check(*args, **kw)


def guard_disc(args, solver="cholmod", **kw):
    """:func:`femnet.guard.check_memory` for the disc of ``--R`` at ``--L-over-lc``.

    Other keywords go to :func:`~femnet.guard.check_memory`.
    """
    from femnet.guard import disc_dofs
    check_density(args)
    n = disc_dofs(args.L_over_lc, args.R * args.L, args.L)
    kw.setdefault("what", f"a disc of R = {args.R:g} L at L/l_c = {args.L_over_lc:g}")
    return check_memory(n, solver=solver, **kw)


#: the linear solvers of :func:`femnet.solvers.base.make_solver`
SOLVER_NAMES = ("cholmod", "cholespy", "superlu", "amg")
#: the numeric options each accepts after ``name:`` (integers where named so)
SOLVER_OPTIONS = {"direct": ("tol", "max_refine", "floppy_tol"), "amg": ("tol", "maxiter")}
INT_OPTIONS = ("max_refine", "maxiter")
#: smallest relative tolerance a double-precision residual can certify (about 4.5 eps)
MIN_TOL = 1e-15


def parse_solver(text, options=True):
    """``cholmod`` / ``superlu`` / ``amg`` / ``amg:tol=1e-8,maxiter=100`` -> ``(name, opts)``.

    ``options=False`` refuses the ``:k=v`` part (commands that pass only a name).
    """
    name, _, rest = text.partition(":")
    if name not in SOLVER_NAMES or (rest and not options):
        form = "[:tol=..,maxiter=..]" if options else ""
        raise FemnetError(f"argument --solver: expected one of {', '.join(SOLVER_NAMES)}"
                          f"{form}, got {text!r}")
    allowed = SOLVER_OPTIONS["amg" if name == "amg" else "direct"]
    opts = {}
    for item in filter(None, rest.split(",")):
        k, _, v = item.partition("=")
        if k not in allowed:
            raise FemnetError(f"argument --solver: {name} takes options {', '.join(allowed)}, "
                              f"got {item!r}")
        try:
            opts[k] = int(v) if k in INT_OPTIONS else float(v)
        except ValueError:
            opts[k] = math.nan
        # tolerances are relative: below 1, and above what double precision certifies
        low, top = (0, math.inf) if k in INT_OPTIONS else (MIN_TOL, 1.0)
        if not (math.isfinite(opts[k]) and low <= opts[k] < top and opts[k] > 0):
            kind = ("a positive integer" if k in INT_OPTIONS
                    else f"a number in (0, 1), at least {MIN_TOL:g}")
            raise FemnetError(f"argument --solver: option {k} expects {kind}, got {v!r}")
    return name, opts


def accumulator_bytes(grid, dim=2):
    """Bytes of the accumulators of a results file (``femnet ensemble``, ``femnet greens``)
    with the grid ``dict(n_batches, nr, nt, nc)`` (``dim=3``: the shells of
    :mod:`femnet.ensemble.grid3d`, no Cartesian map)."""
    from femnet.ensemble.grid import NCART, NENERGY, NPOLAR, NSCALAR
    B, nr, nt, nc = (float(grid[k]) for k in ("n_batches", "nr", "nt", "nc"))
    if dim == 3:
        from femnet.ensemble.grid3d import NSCALAR3, NSHELL
        return 8.0 * (B * nr * (nt * NSHELL + NENERGY) + B * NSCALAR3)
    return 8.0 * (B * nr * (nt * NPOLAR + NENERGY) + B * NSCALAR + nc * nc * NCART)


def check_run_args(args):
    """``--workers`` sizes the local pool: refused with ``--scheduler``, where
    the scheduler's own workers run the networks; ``--scheduler`` needs dask
    distributed installed."""
    import importlib.util
    refuse_unused(args, "applies only to local runs (without --scheduler)",
                  args.scheduler is not None, workers="--workers")
    if args.scheduler is not None and importlib.util.find_spec("distributed") is None:
        raise FemnetError("--scheduler needs dask distributed: pip install 'femnet[dask]'")


def add_run_args(p, radial_help, cart_help, batches_help="jackknife batches (new files; default 64)"):
    """The execution and binning options shared by ``femnet ensemble`` and
    ``femnet greens``: ``--workers``, ``--scheduler``, the grid sizes,
    ``--batches``, ``--block``, ``--flush-interval``."""
    p.add_argument("--workers", type=positive_int, default=None,
                   help="local worker processes (default: all cores; 1 = in-process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask distributed scheduler, e.g. tcp://host:8786")
    p.add_argument("--radial-bins", type=positive_int, default=None, dest="nr", help=radial_help)
    p.add_argument("--angular-bins", type=positive_int, default=None, dest="nt",
                   help="angular bins over [0, 2 pi) (new files; default 64)")
    p.add_argument("--cart-bins", type=positive_int, default=None, dest="nc", help=cart_help)
    p.add_argument("--batches", type=positive_int, default=None, dest="n_batches", help=batches_help)
    p.add_argument("--block", type=positive_int, default=None,
                   help="networks per task (performance only; results do not depend on it)")
    p.add_argument("--flush-interval", type=nonnegative_float, default=5.0,
                   help="seconds between atomic saves (default 5)")


def add_periodic_args(p, dim3=False):
    """The options that pick the periodic networks (``femnet bulk`` and
    ``femnet shear`` must draw the same ones): ``--box``, ``-n``, ``--seed``,
    ``--wrap``; plus the network arguments without ``--R`` (``dim3``: the
    command also takes ``--dim 3``, and ``--box`` says so)."""
    add_network_args(p, R=False)
    sides = ("one value (a square, with --dim 3 a cube), Lx Ly, or with --dim 3 Lx Ly Lz" if dim3
             else "one value (square) or Lx Ly")
    p.add_argument("--box", type=positive_float, nargs="+", default=[3.0], metavar="SIDE",
                   help=f"periodic box side(s) in units of L: {sides}; each > 2 (default 3)")
    p.add_argument("-n", type=positive_int, default=10, help="number of networks (default 10)")
    p.add_argument("--seed", type=seed_int, default=0, help="base seed; network i uses seed+i (default 0)")
    p.add_argument("--wrap", choices=["both", "any"], default="both",
                   help="keep clusters wrapping in both directions (default) or any")


def add_lattice_args(p):
    """``--lattice``, ``--cells``, ``--bond-p``, ``--crosslinks``: the 3D lattices of
    ``femnet bulk`` and ``femnet shear`` (:func:`femnet.bulk.ensemble.make_lattice`)."""
    p.add_argument("--lattice", choices=["sc", "fcc"], default=None,
                   help="--dim 3: simple-cubic or FCC lattices instead of random rods (bonds of "
                        "length --L, bending length --l-b, default 1; network i: bond draw seed+i)")
    p.add_argument("--cells", type=positive_int, default=None, help="--lattice: cells per side (default 4)")
    p.add_argument("--bond-p", type=positive_float, default=None, dest="bond_p",
                   help="--lattice: probability of keeping each bond (default 1: undiluted)")
    p.add_argument("--crosslinks", choices=["hinged", "welded"], default=None,
                   help="--lattice: every site hinged (default) or welded")


def network_progress(total):
    """``(callback, close)`` of a progress bar over ``total`` networks on stderr
    (tqdm, only when stderr is a terminal: as the runs of ``femnet ensemble``);
    ``callback(result)`` counts one network done."""
    from femnet.runs.runner import Progress
    bar = Progress(total, 0, True)
    return (lambda result: bar.update(1)), bar.close


def refuse_total_failure(results, status_counts, what):
    """A periodic ensemble (``femnet bulk``, ``femnet shear``) in which no network
    has ``what``: ``FemnetError`` with the counts by status and the first
    network's own reason (exit status 2 instead of a table of NaN)."""
    if any(r.valid for r in results):
        return
    kinds = ", ".join(f"{k}: {v}" for k, v in sorted(status_counts.items()))
    first = results[0]
    raise FemnetError(f"no network of {len(results)} has {what} ({kinds}); seed {first.seed}: "
                      f"{first.reason or first.status}")


def report_failed_networks(results, status_counts, what):
    """One stderr line naming the networks of a periodic ensemble (``femnet bulk``,
    ``femnet shear``) that have no ``what``: their count by status and their seeds."""
    import sys
    bad = [r for r in results if not r.valid]
    if bad:
        kinds = ", ".join(f"{k}: {v}" for k, v in sorted(status_counts.items()))
        print(f"# {len(bad)} of {len(results)} networks have no {what} ({kinds}); "
              f"seeds {' '.join(str(r.seed) for r in bad)}", file=sys.stderr)
