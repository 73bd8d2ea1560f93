"""``femnet solve``: a problem file (``.json``) or a generated network (``.npz``).

A problem file is solved as given (its own supports and loads); a network
takes a point force (``--load monopole``) or a motor dipole (``--load
dipole``) at its origin crosslink.  Both go through the one frame solve
(:func:`femnet.frame.response.solve`) and write the one solution format
(:func:`femnet.io.npz.save_solution`) and VTU writer.
"""

from femnet.solvers.petsc import ENGINES
from femnet.cli.common import (add_segment_elements_arg, check_outputs, finite_float, nonzero_float,
                               parse_solver, positive_float, positive_int, refuse_unused)

#: largest absolute ``--angle`` in degrees: beyond, doubles are spaced more than a degree apart
MAX_ANGLE = 2.0 ** 52

#: exit status of a nonlinear solve whose final state is written but not stable
UNSTABLE = 3
#: bytes one load increment of ``--nonlinear`` keeps: the ``path_*`` numbers as
#: Python floats in lists (32 bytes each), then as arrays
PATH_ROW_BYTES = 40 * 10


def add_parser(sub):
    p = sub.add_parser("solve", help="solve a problem file, or a point force / dipole on a network")
    p.add_argument("network", metavar="PROBLEM",
                   help="problem .json (docs/problems.md) or network .npz written by 'femnet network'")
    p.add_argument("--load", choices=["monopole", "dipole"], default=None,
                   help="networks only: point force (default) or force dipole at the origin")
    p.add_argument("--angle", type=finite_float, default=None,
                   help="networks, monopole: force angle in degrees to the first filament at the "
                        "origin (default 0)")
    p.add_argument("--f", type=nonzero_float, default=None,
                   help="networks, monopole: force magnitude (default 1)")
    p.add_argument("--delta", type=nonzero_float, default=None,
                   help="networks, dipole: shift (default 1; linear)")
    p.add_argument("--solver", default="cholmod",
                   help="cholmod (default) | cholespy | superlu | amg[:tol=..,maxiter=..]")
    p.add_argument("--engine", choices=ENGINES, default="femnet",
                   help="femnet (default: --solver) | petsc (MUMPS Cholesky) | petsc-gamg (GAMG-CG): "
                        "PETSc through petsc4py, run under mpiexec -n N (docs/3d.md); linear only")
    p.add_argument("--ordering", choices=["auto", "amd", "nd"], default=None,
                   help="fill-reducing ordering of the Cholesky factor: auto (default: nested "
                        "dissection from 5000 dofs on) | amd | nd (METIS on the node graph)")
    p.add_argument("--midpoints", action="store_true",
                   help="networks only: keep explicit midpoint nodes (default: condensed)")
    p.add_argument("--min-segment", type=positive_float, default=None, dest="min_segment",
                   help="problem files only: contract segments shorter than this length "
                        "(default: none, solved as given)")
    p.add_argument("--nonlinear", action="store_true",
                   help="problem files only: geometrically nonlinear (corotational) solve; loads and "
                        "prescribed displacements scale with the load factor (docs/nonlinear.md)")
    p.add_argument("--steps", type=positive_int, default=None,
                   help="with --nonlinear: load-factor increments (default 10; halved where needed; "
                        "at most 10^6)")
    p.add_argument("--arc-length", action="store_true", dest="arc_length",
                   help="with --nonlinear: arc-length continuation through limit points (first step "
                        "1/STEPS of the load, then adapted); path_load may decrease")
    p.add_argument("--branch", choices=["stable", "primary"], default=None,
                   help="with --nonlinear: at a bifurcation follow the stable branch (default) or keep "
                        "the primary one (its states beyond are unstable: the file is written with "
                        "status 'unstable' and the exit status is 3)")
    add_segment_elements_arg(p)
    p.add_argument("-o", "--output", default="sol.npz")
    p.add_argument("--vtu", help="also write a VTU file (line cells, member forces as cell data)")
    p.add_argument("--compress", action="store_true",
                   help="zlib-compress the solution .npz (about a third smaller, slower to write)")
    return p


def run(args):
    from femnet.errors import FemnetError
    refuse_unused(args, "applies to femnet's own solvers, not --engine petsc", args.engine != "femnet",
                  nonlinear="--nonlinear", ordering="--ordering")
    refuse_unused(args, "needs --nonlinear", not args.nonlinear, arc_length="--arc-length",
                  steps="--steps", segment_elements="--segment-elements", branch="--branch")
    refuse_unused(args, "applies only to the direct solvers (cholmod, cholespy, superlu)",
                  args.solver.partition(":")[0] == "amg", ordering="--ordering")
    if str(args.network).endswith(".json"):
        refuse_unused(args, "applies only to networks (.npz), not problem files", True,
                      load="--load", angle="--angle", f="--f", delta="--delta",
                      midpoints="--midpoints")
        return _run_problem(args)
    if args.nonlinear:
        raise FemnetError("--nonlinear needs a problem file (.json); 'femnet problem' converts networks")
    refuse_unused(args, "applies only to problem files (.json)", True, min_segment="--min-segment")
    if args.angle is not None and not abs(args.angle) < MAX_ANGLE:
        raise FemnetError(f"argument --angle: expected |angle| below {MAX_ANGLE:g} degrees (larger "
                          f"ones do not resolve a degree), got {args.angle:g}")
    dipole = args.load == "dipole"
    refuse_unused(args, "applies only to --load monopole", dipole, angle="--angle", f="--f")
    refuse_unused(args, "applies only to --load dipole", not dipole, delta="--delta")
    return _run_network(args)


def _run_problem(args):
    from femnet.errors import FemnetError
    from femnet.cli.common import check_memory
    from femnet.guard import check_steps
    from femnet.problem import Problem, solve

    check_outputs([("-o", args.output), ("--vtu", args.vtu)], [("PROBLEM", args.network)])
    name, solver_opts = parse_solver(args.solver)
    steps = args.steps or 10
    path_bytes = check_steps(steps, PATH_ROW_BYTES, option="--steps") if args.nonlinear else 0.0
    prob = Problem.read(args.network)
    # translations of every node plus one rotation (3D: three) per segment end, at most
    n_rot = 1 if prob.dim == 2 else 3
    check_memory(prob.dim * prob.n_nodes + 2 * n_rot * prob.n_segments, name, dim=prob.dim,
                 what=f"solving {args.network}", extra_bytes=path_bytes)
    from femnet.solvers.petsc import engine_solver, is_root
    solver = engine_solver(args.engine, (name, dict(solver_opts, ordering=args.ordering or "auto")))
    path = {}
    if args.nonlinear:
        if args.min_segment is not None:
            raise FemnetError("--min-segment is not available with --nonlinear")
        from femnet.nonlinear.problem import solve_problem_nonlinear
        try:
            sol, path = solve_problem_nonlinear(prob, steps=steps, solver=solver,
                                                arc_length=args.arc_length,
                                                segment_elements=args.segment_elements or "auto",
                                                branch=args.branch or "stable")
        except FemnetError as exc:
            # the library names arc-length continuation; the command line names its flag
            if "arc-length continuation follows" in str(exc) and not args.arc_length:
                raise type(exc)(f"{exc} (--arc-length)") from None
            raise
    else:
        sol = solve(prob, solver=solver, min_length=args.min_segment,
                    argument_names={"min_length": "--min-segment"})
    if not is_root():                 # MPI: rank 0 alone writes and prints
        return 0
    _write(args, sol, path)
    for note in sol.notes:
        print(f"note: {note}")
    print(f"{prob.n_nodes} nodes, {prob.n_segments} segments, {prob.n_fibres} fibres: energy "
          f"{sol.energy:.6g}, max |u| {abs(sol.displacement).max():.6g}, max |N| "
          f"{abs(sol.axial_force[sol.axial_force == sol.axial_force]).max():.6g}; "
          f"{sol.info.summary()} -> {args.output}")
    if sol.status != "ok":
        import sys
        print(f"femnet: the final state is {sol.status} (negative eigenvalues of the tangent; "
              f"--branch primary kept the primary branch): written with status '{sol.status}'",
              file=sys.stderr)
        return UNSTABLE
    return 0


def _run_network(args):
    from femnet.frame.dofs import make_dofs
    from femnet.frame.response import solve
    from femnet.cli.common import check_memory
    from femnet.io.npz import load_network

    check_outputs([("-o", args.output), ("--vtu", args.vtu)], [("PROBLEM", args.network)])
    net = load_network(args.network)
    if net.origin < 0:
        from femnet.errors import FemnetError
        raise FemnetError(f"{args.network}: no origin crosslink to load (a periodic network); "
                          "'femnet bulk' and 'femnet greens' load periodic networks, and "
                          "'femnet problem --network' writes a problem file for loads of your own")
    solver = parse_solver(args.solver)
    check_memory(make_dofs(net, midpoints=args.midpoints).n_dof, solver,
                 what=f"solving {args.network}")
    load = args.load or "monopole"
    opts = ({"delta": 1.0 if args.delta is None else args.delta} if load == "dipole" else
            {"angle": args.angle or 0.0, "f": 1.0 if args.f is None else args.f})
    from femnet.solvers.petsc import engine_solver, is_root
    (sol,) = solve(net, [(load, opts)],
                   solver=engine_solver(args.engine, (solver[0], dict(solver[1], ordering=args.ordering or "auto"))),
                   midpoints=args.midpoints, members=True)
    if not is_root():                 # MPI: rank 0 alone writes and prints
        return 0
    _write(args, sol)
    u0 = sol.displacement[net.origin]
    print(f"{sol.load.name}: u(origin) = ({u0[0]:.6g}, {u0[1]:.6g}), energy {sol.energy:.6g} "
          f"(stretching fraction {sol.stretch_energy.sum() / sol.energy:.3f}); "
          f"{sol.info.summary()} -> {args.output}")
    return 0


def _write(args, sol, extra=None):
    """The one solution file (and VTU) of every solve."""
    from femnet.io.npz import save_solution
    save_solution(args.output, sol, extra=extra, compress=args.compress)
    if args.vtu:
        from femnet.io.vtu import write_vtu
        write_vtu(args.vtu, sol.geometry, sol)
