"""``femnet shear``: large simple shear of periodic networks (strain stiffening).

``femnet shear --L-over-lc 29.1 --lambda-over-L 0.191 --box 3 -n 10 --seed 1
--strain-max 0.5 --steps 25 --csv`` shears the networks of ``femnet bulk``
with the same arguments (network ``i``: seed ``s + i``) and prints one row per
strain step (``gamma = 0`` first; by default ``K`` geometric steps from
``strain-max / 50000``, ``--spacing linear`` for equal ones) of ensemble means with the columns
``strain,stress,stress_se,modulus,modulus_se,energy,normal_stress,sfrac``:
shear stress per area ``dW/dgamma``, the differential modulus ``d stress /
d strain`` from the consistent tangent, energy per area, normal stress
``sigma_yy`` (tension > 0) and the stretching fraction of the energy
(:mod:`femnet.nonlinear.shear`).  Networks without a curve (no wrapping
cluster, a step that did not converge) are counted on stderr, never
averaged; where no network has a curve the command fails (exit status 2)
with the first one's reason.  ``-o FILE.npz`` also writes every network's curve with the
parameters, seeds and femnet version.  ``-o FILE.h5`` runs the networks
through the resumable ensemble runner into an HDF5 file
(:mod:`femnet.nonlinear.shear_store`): killed at any moment, the same command
resumes to the same bits; with a larger ``-n`` it extends the file; on a
complete file it prints the table; ``--scheduler`` runs on Dask.

``--dim 3`` shears the random rods of ``femnet bulk --dim 3`` (``--box`` one
side or three, ``--capture D``), or with ``--lattice sc|fcc`` its lattices
(``--cells``, ``--bond-p``, ``--crosslinks``, bonds of length ``--L``, bending
length ``--l-b``); ``--shear AB`` picks the plane (axis ``A`` moves by
``gamma`` times coordinate ``B``, default ``xy``, in 2D also ``yx``).  Its table
adds the columns ``sigma_xx,sigma_yy,sigma_zz,buckled``: the three normal
stresses and the mean number of segments compressed to their own Euler load.
"""

from femnet.cli.common import (add_lattice_args, add_periodic_args, add_segment_elements_arg, check_density,
                               check_length, check_output, network_progress, nonnegative_float, positive_float,
                               positive_int, refuse_total_failure, refuse_unused, report_failed_networks,
                               stiffness_kwargs)
from femnet.errors import FemnetError


#: strains whose energies (~ strain^2) and stresses stay normal doubles
MIN_STRAIN, MAX_STRAIN = 1e-150, 1e150

#: strain grid of femnet shear (docs/nonlinear.md, "The first step and the linear G")
DEFAULT_SPACING = "log"
#: output names written as HDF5 through the resumable runner (others: npz)
H5_SUFFIXES = (".h5", ".hdf5")


#: the flags of the library's arguments (:meth:`femnet.errors.FemnetError.worded`)
FLAGS = {"strain_max": "--strain-max", "steps": "--steps", "spacing": "--spacing", "log_from": "--log-from"}


def add_parser(sub):
    p = sub.add_parser("shear", help="large simple shear of periodic networks: stiffening curves")
    add_periodic_args(p, dim3=True)
    p.add_argument("--dim", type=int, choices=[2, 3], default=2,
                   help="2: sticks in a plane (default); 3: random rods (or --lattice) in a periodic box")
    p.add_argument("--shear", default=None, metavar="AB",
                   help="shear plane: axis A moves by gamma times coordinate B (default xy; 2D: xy or "
                        "yx; 3D: any two of x, y, z)")
    p.add_argument("--capture", type=float, default=None, metavar="D",
                   help="--dim 3 rods: capture distance of the crosslinks in units of L (default 0.05 l_c)")
    add_lattice_args(p)
    p.add_argument("--strain-max", type=positive_float, default=0.5, dest="strain_max",
                   help="largest shear strain gamma (default 0.5)")
    p.add_argument("--steps", type=positive_int, default=25, help="strain steps (default 25)")
    p.add_argument("--spacing", choices=["linear", "log"], default=DEFAULT_SPACING,
                   help=f"strain grid: equal steps, or geometric from --log-from to --strain-max "
                        f"(default {DEFAULT_SPACING}: resolves the linear regime, docs/nonlinear.md)")
    p.add_argument("--log-from", type=positive_float, default=None, dest="log_from", metavar="GMIN",
                   help="with --spacing log: first strain (default strain-max / 50000)")
    add_segment_elements_arg(p)
    p.add_argument("--workers", type=positive_int, default=1, help="parallel processes (default 1)")
    p.add_argument("--csv", action="store_true", help="print comma-separated values")
    p.add_argument("-o", "--output",
                   help="also write every network's curve: FILE.npz, or FILE.h5 (HDF5, resumable: "
                        "the same command resumes or extends it)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="with -o FILE.h5: run on an existing Dask distributed scheduler")
    p.add_argument("--block", type=positive_int, default=None,
                   help="with -o FILE.h5: networks per task (performance only)")
    p.add_argument("--flush-interval", type=nonnegative_float, default=None, dest="flush_interval",
                   help="with -o FILE.h5: seconds between atomic saves (default 5)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="with -o FILE.h5: no progress bar or resume messages")
    p.set_defaults(L_over_lc=None, box=None)     # 29.1, 3 where they apply (not to a lattice): told apart from given
    return p


def _fmt(x):
    return "nan" if x != x else f"{x:.6g}"


def run(args):
    import sys

    import numpy as np

    from femnet.guard import check_steps
    from femnet.nonlinear.shear import columns, fields, shear_ensemble, simple_shear, strain_steps, summarize

    check_output(args.output)
    dim = args.dim
    refuse_unused(args, "needs --dim 3", dim == 2, capture="--capture", lattice="--lattice")
    refuse_unused(args, "needs --lattice", not args.lattice, cells="--cells", bond_p="--bond-p",
                  crosslinks="--crosslinks")
    if args.shear is not None:
        try:
            simple_shear(dim, args.shear)
        except FemnetError as exc:
            raise FemnetError(f"argument --shear: {exc}") from None
    if args.lattice:
        refuse_unused(args, "applies to random networks, not --lattice (a box of --cells cells of side "
                      "--L, bending length --l-b)", True, L_over_lc="--L-over-lc", box="--box",
                      lambda_over_L="--lambda-over-L", min_segment="--min-segment", capture="--capture")
        check_length(args)
        args.L_over_lc = float("nan")             # recorded: no density, the lattice's keywords instead
        box, kw = _lattice_box(args)
    else:
        args.L_over_lc = 29.1 if args.L_over_lc is None else args.L_over_lc
        args.box = [3.0] if args.box is None else args.box
        box, kw = _random_box(args)
    for opt, value in (("--strain-max", args.strain_max), ("--log-from", args.log_from)):
        if value is not None and not MIN_STRAIN <= value <= MAX_STRAIN:
            raise FemnetError(f"argument {opt}: expected a strain in [{MIN_STRAIN:g}, "
                              f"{MAX_STRAIN:g}] (energies ~ strain^2 must stay within double "
                              f"precision), got {value:g}")
    # one network per worker in memory, and every network's row per strain step
    rows = check_steps(args.steps, 8.0 * (len(fields(dim)) + 1) * args.n)
    strains = strain_steps(args.strain_max, args.steps, args.spacing, args.log_from)
    _check_memory(args, box, kw, rows)
    kw["segment_elements"] = args.segment_elements or "auto"
    if args.shear not in (None, "xy"):
        kw["shear"] = args.shear
    h5 = bool(args.output) and args.output.lower().endswith(H5_SUFFIXES)
    if not h5:
        for opt, v in (("--scheduler", args.scheduler), ("--block", args.block),
                       ("--flush-interval", args.flush_interval), ("-q", args.quiet or None)):
            if v is not None:
                raise FemnetError(f"{opt} needs -o FILE.h5 (a resumable HDF5 run)")
        step, done = network_progress(args.n)
        try:
            results = shear_ensemble(args.L_over_lc, box, args.n, args.seed, strains, workers=args.workers,
                                     L=args.L, wrap=args.wrap, progress=step, **kw)
        finally:
            done()
    else:   # every shear_run keyword of the call above, recorded in the file and forwarded
        results = _run_h5(args, box, strains, L=args.L, wrap=args.wrap, **kw)
    summ = summarize(results)
    refuse_total_failure(results, summ["status"], "a shear curve")
    sep = "," if args.csv else " "
    lines = [sep.join(columns(dim))] + [sep.join(_fmt(v) for v in row) for row in summ["table"]]
    if not args.csv:
        w = max(len(s) for line in lines for s in line.split(sep))
        lines = [" ".join(s.rjust(w) for s in line.split(sep)) for line in lines]
    print("\n".join(lines))
    good = [r for r in results if r.valid]
    if good:
        its = np.concatenate([r.iterations for r in good])
        n_floor = sum(r.at_floor for r in good)
        floor = (f"; {n_floor} substeps converged at the residual's rounding floor (relative floor "
                 f"<= {max(r.residual_floor for r in good):.1e}) instead of 1e-8" if n_floor else "")
        unresolved = sum(r.unresolved for r in good)
        split = (f"; {unresolved} segments reached a quarter of their Euler load in compression in one "
                 f"element (not split: check with --segment-elements 6)" if unresolved else "")
        print(f"# {len(good)} networks averaged; Newton iterations per step: mean {its.mean():.1f}, "
              f"max {its.max()}; modulus from the consistent tangent{floor}{split}", file=sys.stderr)
    report_failed_networks(results, summ["status"], "curve")
    if args.output and not h5:
        _write(args, box, kw, strains, results, summ)
    return 0


def _random_box(args):
    """``(box, shear_run keywords)`` of random networks (2D sticks, 3D rods), checked."""
    import math
    dim = args.dim
    if len(args.box) not in (1, dim):
        raise FemnetError("argument --box: expected one side or " + {2: "two (Lx Ly)", 3: "three (Lx Ly Lz)"}[dim])
    if not all(math.isfinite(b) and b > 2 for b in args.box):
        raise FemnetError(f"argument --box: expected sides > 2 (in units of L), got {args.box}")
    if args.capture is not None and not (math.isfinite(args.capture) and 0 < args.capture < 1):
        raise FemnetError(f"argument --capture: expected a distance in (0, 1) (units of L), got {args.capture}")
    check_density(args)
    box = [b * args.L for b in args.box] * (dim if len(args.box) == 1 else 1)
    kw = stiffness_kwargs(args)
    if args.min_segment is not None:
        kw["min_segment"] = args.min_segment
    if dim == 3:
        kw["dim"] = 3
        if args.capture is not None:
            kw["capture"] = args.capture * args.L
    return box, kw


def _lattice_box(args):
    """``(box, shear_run keywords)`` of ``--lattice``."""
    cells, bond_p = args.cells or 4, 1.0 if args.bond_p is None else args.bond_p
    if not bond_p <= 1:
        raise FemnetError(f"argument --bond-p: expected a probability in (0, 1], got {bond_p:g}")
    lattice = dict(kind=args.lattice, cells=cells, p=bond_p, crosslinks=args.crosslinks or "hinged")
    return [cells * args.L] * 3, dict(lattice=lattice, l_b=1.0 if args.l_b is None else args.l_b)


def _check_memory(args, box, kw, rows):
    """Refuse a run whose one network per worker (the linear estimate of its dofs) and
    rows ``rows`` (bytes) would not fit."""
    from femnet.cli.common import check_memory
    from femnet.guard import box_dofs
    workers = f" on {args.workers} workers" if args.workers > 1 else ""
    fewer = ["fewer --workers"] * (args.workers > 1)
    if args.lattice:
        c = kw["lattice"]["cells"]
        sites, lines = (c ** 3, 3) if args.lattice == "sc" else (4 * c ** 3, 6)
        check_memory(sites * (3 + 3 * lines), "cholmod", dim=3, copies=args.workers, extra_bytes=rows,
                     what=f"a {args.lattice} lattice of {c}^3 cells" + workers,
                     ways=["fewer --cells"] + fewer)
        return
    fill = 1.0
    if args.dim == 3:
        from femnet.solvers.memory import rods_fill
        fill = rods_fill(args.L_over_lc, *([] if args.capture is None else [args.capture * args.L_over_lc]))
    check_memory(box_dofs(args.L_over_lc, box, args.L, kw.get("capture")), "cholmod", dim=args.dim,
                 copies=args.workers, extra_bytes=rows, fill=fill,
                 what=f"a periodic box {' x '.join(f'{b:g}' for b in box)} at L/l_c = {args.L_over_lc:g}"
                 + workers, ways=["a smaller --box or --L-over-lc"] + fewer)


def _run_h5(args, box, strains, **kw):
    """Run, resume or extend ``-o FILE.h5`` with the ``shear_run`` keywords ``kw``;
    the results of every network in the file."""
    import sys

    from femnet.nonlinear.shear_store import make_shear_params, run_shear

    grid = dict(strain_max=args.strain_max, steps=args.steps, spacing=args.spacing, log_from=args.log_from)
    params = make_shear_params(args.L_over_lc, box, args.seed, strains, grid=grid, **kw)

    def log(msg):
        if not args.quiet:
            print(msg, file=sys.stderr)

    flush = 5.0 if args.flush_interval is None else args.flush_interval
    store = run_shear(args.output, args.n, params, workers=args.workers, scheduler=args.scheduler,
                      block=args.block, flush_interval=flush, progress=not args.quiet, log=log)
    return store.results


def _write(args, box, kw, strains, results, summ):
    from femnet.io.shear import save_shear
    from femnet.nonlinear.shear import columns, fields
    from femnet.nonlinear.shear_store import later_keywords, result_arrays

    dim = args.dim
    # the tension refinement's tolerance of an ``auto`` run recorded, as the HDF5 file does
    params = dict(L_over_lc=args.L_over_lc, L=args.L, box=[float(b) for b in box], n=args.n,
                  seed=args.seed, strain_max=args.strain_max, steps=args.steps, spacing=args.spacing,
                  log_from=args.log_from, wrap=args.wrap, **later_keywords(kw))
    save_shear(args.output, params, strains, columns(dim), summ["table"],
               result_arrays(results, len(strains), fields(dim)))
