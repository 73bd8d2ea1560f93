"""``femnet bulk``: bulk moduli of periodic networks (one row per network).

``femnet bulk --L-over-lc 29.1 --lambda-over-L 0.191 --box 3 -n 20 --seed 1 --csv``
prints a header, one row per network (seed ``s + i``) with columns
``seed G Y nu B G_aff Y_aff nu_aff sfrac_shear`` (``_aff`` from the exact
affine tensor of that same network) and a last row ``mean`` over the
networks that have moduli.  Networks without moduli (no wrapping cluster,
floppy, ill-conditioned) are printed with ``nan`` and counted on stderr; where
no network has moduli the command fails (exit status 2) with the first one's reason.
``-o FILE`` writes the same table with the parameters as ``#`` comment lines,
an extra ``status`` column and a ``sem`` row.  A progress bar of networks
(tqdm) runs on stderr when it is a terminal.

``--dim 3`` measures random rods in a periodic box (``--box`` one side or
three, ``--capture D`` the capture distance in units of L, default that of
:mod:`femnet.network.rods3d`): the 6 x 6 tensor and the columns
``seed G K E nu G_aff K_aff nu_aff sfrac_shear aniso`` (isotropic projection,
:mod:`femnet.bulk.moduli`; ``sfrac_shear`` over the three shears).  The
solver is ``auto`` (:mod:`femnet.solvers.auto`): CHOLMOD in 2D, and in 3D
CHOLMOD or AMG-CG by the measured crossover for the six strain columns and
the memory; the memory check counts the solver it will use.
"""

from femnet.cli.common import (add_lattice_args, add_periodic_args, check_density, check_length, check_output,
                               network_progress, refuse_total_failure, refuse_unused, report_failed_networks,
                               stiffness_kwargs)
from femnet.errors import FemnetError
from femnet.solvers.petsc import ENGINES


#: what every network's row keeps until the table is printed (its tensors and values), bytes
ROW_BYTES = 4096


def add_parser(sub):
    p = sub.add_parser("bulk", help="shear/Young's/bulk moduli and Poisson ratio of periodic networks")
    add_periodic_args(p, dim3=True)
    p.add_argument("--csv", action="store_true", help="print comma-separated values")
    p.add_argument("-o", "--output", help="also write the table and parameters to this file")
    p.add_argument("--ordering", choices=["auto", "amd", "nd"], default="auto",
                   help="fill-reducing ordering of the Cholesky factor (default auto)")
    p.add_argument("--dim", type=int, choices=[2, 3], default=2,
                   help="2: sticks in a plane (default); 3: random rods in a periodic box")
    p.add_argument("--engine", choices=ENGINES, default="femnet",
                   help="femnet (default: its own solvers) | petsc (MUMPS Cholesky) | petsc-gamg "
                        "(GAMG-CG): PETSc through petsc4py, run under mpiexec -n N (docs/3d.md)")
    p.add_argument("--capture", type=float, default=None, metavar="D",
                   help="3D only: capture distance of the rods' crosslinks in units of L "
                        "(default 0.05 l_c)")
    add_lattice_args(p)
    p.set_defaults(L_over_lc=None, box=None)     # 29.1, 3 where they apply (not to a lattice): told apart from given
    return p


def _fmt(x):
    return "nan" if x != x else f"{x:.6g}"


def run(args):
    import math

    from femnet.bulk.ensemble import bulk_ensemble
    from femnet.cli.common import check_memory
    from femnet.guard import box_dofs
    from femnet.solvers.auto import choose

    dim = args.dim
    refuse_unused(args, "needs --lattice", not args.lattice, cells="--cells", bond_p="--bond-p",
                  crosslinks="--crosslinks")
    if args.lattice:
        return _run_lattice(args)
    args.L_over_lc = 29.1 if args.L_over_lc is None else args.L_over_lc
    args.box = [3.0] if args.box is None else args.box
    if len(args.box) not in (1, dim):
        raise FemnetError("argument --box: expected one side or "
                          + {2: "two (Lx Ly)", 3: "three (Lx Ly Lz)"}[dim])
    if not all(math.isfinite(b) and b > 2 for b in args.box):
        raise FemnetError(f"argument --box: expected sides > 2 (in units of L), got {args.box}")
    if args.capture is not None and dim == 2:
        raise FemnetError("argument --capture: only with --dim 3 (2D sticks cross)")
    if args.capture is not None and not (math.isfinite(args.capture) and 0 < args.capture < 1):
        raise FemnetError("argument --capture: expected a distance in (0, 1) (units of L), "
                          f"got {args.capture}")
    check_density(args)
    check_output(args.output)
    box = [b * args.L for b in args.box] * (dim if len(args.box) == 1 else 1)
    capture = None if args.capture is None else args.capture * args.L
    n_dof = box_dofs(args.L_over_lc, box, args.L, capture)
    choice = choose(n_dof, dim, dim * (dim + 1) // 2)         # "auto" for the Voigt strains
    # PETSc's factor is split over the ranks: the memory each holds whole is the model's, O(dofs)
    local = choice == "amg" or args.engine != "femnet"
    from femnet.solvers.memory import rods_fill
    l_c = args.L / args.L_over_lc
    check_memory(n_dof, "amg" if local else "cholmod", dim=dim, extra_bytes=ROW_BYTES * args.n,
                 fill=rods_fill(args.L_over_lc, *([] if capture is None else [capture / l_c])) if dim == 3 else 1.0,
                 what=f"a periodic box {' x '.join(f'{b:g}' for b in box)} at L/l_c = {args.L_over_lc:g}",
                 ways=["a smaller --box or --L-over-lc", "a smaller -n"]
                 + (["--engine petsc under mpiexec over several machines"] if dim == 3 else []))
    kw = stiffness_kwargs(args)
    if args.min_segment is not None:
        kw["min_segment"] = args.min_segment
    if capture is not None:
        kw["capture"] = capture
    from femnet.solvers.petsc import engine_solver, is_root
    solver = engine_solver(args.engine, ("auto", {"ordering": args.ordering}))
    step, done = network_progress(args.n)
    try:
        results = bulk_ensemble(args.L_over_lc, box, args.n, args.seed, L=args.L, wrap=args.wrap,
                                solver=solver, dim=dim, progress=step, **kw)
    finally:
        done()
    if not is_root():                 # MPI: rank 0 alone prints and writes
        return 0
    return _report(args, box, kw, results)


def _run_lattice(args):
    """``--lattice``: moduli of simple-cubic or FCC lattices (bond draws seed + i)."""
    from femnet.bulk.ensemble import lattice_ensemble
    from femnet.cli.common import check_memory
    if args.dim != 3:
        raise FemnetError("--lattice needs --dim 3")
    refuse_unused(args, "applies to random networks, not --lattice (a box of --cells cells of side "
                  "--L, bending length --l-b)", True, L_over_lc="--L-over-lc", box="--box",
                  lambda_over_L="--lambda-over-L", min_segment="--min-segment", capture="--capture")
    check_output(args.output)
    check_length(args)
    cells, bond_p = args.cells or 4, 1.0 if args.bond_p is None else args.bond_p
    if not bond_p <= 1:
        raise FemnetError(f"argument --bond-p: expected a probability in (0, 1], got {bond_p:g}")
    sites, lines = (cells ** 3, 3) if args.lattice == "sc" else (4 * cells ** 3, 6)
    check_memory(sites * (3 + 3 * lines), "cholmod", dim=3,                # translations, a rotation per line
                 extra_bytes=ROW_BYTES * args.n, what=f"a {args.lattice} lattice of {cells}^3 cells",
                 ways=["fewer --cells", "a smaller -n"])
    kw = dict(lattice=args.lattice, cells=cells, p=bond_p, l_b=1.0 if args.l_b is None else args.l_b,
              a=args.L, crosslinks=args.crosslinks or "hinged")
    step, done = network_progress(args.n)
    try:
        results = lattice_ensemble(args.lattice, cells, args.n, args.seed, progress=step, wrap=args.wrap,
                                   solver=("auto", {"ordering": args.ordering}),
                                   **{k: v for k, v in kw.items() if k not in ("lattice", "cells")})
    finally:
        done()
    return _report(args, [cells * args.L] * 3, kw, results)


def _report(args, box, kw, results):
    """Print the table of ``results`` (and write ``-o``); refuse where no network has moduli."""
    from femnet.bulk.ensemble import columns, summarize
    COLUMNS = columns(args.dim)
    summ = summarize(results)
    refuse_total_failure(results, summ["status"], "moduli")
    sep = "," if args.csv else " "
    lines = [sep.join(COLUMNS)]
    for r in results:
        lines.append(sep.join([str(r.seed)] + [_fmt(r.values[k]) for k in COLUMNS[1:]]))
    lines.append(sep.join(["mean"] + [_fmt(summ["mean"][k]) for k in COLUMNS[1:]]))
    if not args.csv:
        w = max(len(s) for line in lines for s in line.split(sep))
        lines = [" ".join(s.rjust(w) for s in line.split(sep)) for line in lines]
    print("\n".join(lines))
    report_failed_networks(results, summ["status"], "moduli")
    if args.output:
        _write(args, box, kw, results, summ)
    return 0


def _write(args, box, kw, results, summ):
    from femnet import __version__
    from femnet.bulk.ensemble import columns
    from femnet.io.table import write_table
    COLUMNS = columns(args.dim)

    head = [f"femnet {__version__} bulk moduli of periodic networks"]
    head += [] if args.lattice else [f"L_over_lc = {args.L_over_lc}"]
    head += [f"L = {args.L}",
             f"box = {' '.join(f'{b:g}' for b in box)}", f"dim = {args.dim}",
             f"n = {args.n}", f"seed = {args.seed}",
             f"wrap = {args.wrap}"]
    head += [f"{k} = {v}" for k, v in kw.items()]
    head += ["G = C66, Y = 1/S11, nu = -S12/S11 (uniaxial stress along x, lateral and shear "
             "stress relaxed), B = (C11+C22+2C12)/4; _aff: exact affine tensor of the same network"
             if args.dim == 2 else
             "G, K, E, nu: isotropic projection of the 6x6 tensor (K = C_iijj/9, "
             "G = (C_ijij - C_iijj/3)/10); aniso = |C - C_iso|/|C|; _aff: exact affine tensor "
             "of the same network; sfrac_shear: stretching fraction over the three shears",
             f"networks with moduli: {summ['n_valid']} of {summ['n_total']} "
             f"({', '.join(f'{k}: {v}' for k, v in sorted(summ['status'].items()))})"]
    rows = [COLUMNS + ("status",)]
    rows += [[str(r.seed)] + [_fmt(r.values[k]) for k in COLUMNS[1:]] + [r.status] for r in results]
    rows.append(["sem"] + [_fmt(summ["sem"][k]) for k in COLUMNS[1:]] + [""])
    rows.append(["mean"] + [_fmt(summ["mean"][k]) for k in COLUMNS[1:]] + [f"n_valid={summ['n_valid']}"])
    write_table(args.output, head, rows)
