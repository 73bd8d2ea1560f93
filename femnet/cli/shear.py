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
"""

from femnet.cli.common import (add_periodic_args, add_segment_elements_arg, check_density, check_output,
                               network_progress, nonnegative_float, positive_float, positive_int,
                               refuse_total_failure, report_failed_networks, stiffness_kwargs)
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
    add_periodic_args(p)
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
    return p


def _fmt(x):
    return "nan" if x != x else f"{x:.6g}"


def run(args):
    import sys

    import numpy as np

    from femnet.cli.common import check_memory
    from femnet.guard import box_dofs, check_steps
    from femnet.network.periodic import as_box
    from femnet.nonlinear.shear import COLUMNS, FIELDS, shear_ensemble, strain_steps, summarize

    check_output(args.output)
    if len(args.box) not in (1, 2):
        raise FemnetError("argument --box: expected one side or two (Lx Ly)")
    if not all(b > 2 for b in args.box):
        raise FemnetError(f"argument --box: expected sides > 2 (in units of L), got {args.box}")
    check_density(args)
    box = as_box([b * args.L for b in args.box], args.L)
    for opt, value in (("--strain-max", args.strain_max), ("--log-from", args.log_from)):
        if value is not None and not MIN_STRAIN <= value <= MAX_STRAIN:
            raise FemnetError(f"argument {opt}: expected a strain in [{MIN_STRAIN:g}, "
                              f"{MAX_STRAIN:g}] (energies ~ strain^2 must stay within double "
                              f"precision), got {value:g}")
    # one network per worker in memory, and every network's row per strain step
    rows = check_steps(args.steps, 8.0 * (len(FIELDS) + 1) * args.n)
    strains = strain_steps(args.strain_max, args.steps, args.spacing, args.log_from)
    check_memory(box_dofs(args.L_over_lc, box, args.L), "cholmod", copies=args.workers,
                 extra_bytes=rows, what=f"a periodic box {box[0]:g} x {box[1]:g} at L/l_c = "
                 f"{args.L_over_lc:g}" + (f" on {args.workers} workers" if args.workers > 1 else ""),
                 ways=["a smaller --box or --L-over-lc"] + ["fewer --workers"] * (args.workers > 1))
    kw = stiffness_kwargs(args)
    kw["segment_elements"] = args.segment_elements or "auto"
    if args.min_segment is not None:
        kw["min_segment"] = args.min_segment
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
    lines = [sep.join(COLUMNS)] + [sep.join(_fmt(v) for v in row) for row in summ["table"]]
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
    from femnet.nonlinear.shear import COLUMNS
    from femnet.nonlinear.shear_store import later_keywords, result_arrays

    # the tension refinement's tolerance of an ``auto`` run recorded, as the HDF5 file does
    params = dict(L_over_lc=args.L_over_lc, L=args.L, box=[float(b) for b in box], n=args.n,
                  seed=args.seed, strain_max=args.strain_max, steps=args.steps, spacing=args.spacing,
                  log_from=args.log_from, wrap=args.wrap, **later_keywords(kw))
    save_shear(args.output, params, strains, COLUMNS, summ["table"], result_arrays(results, len(strains)))
