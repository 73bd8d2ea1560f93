"""``femnet solve``: solve a monopole or dipole load on a saved network."""

from femnet.cli.common import check_output, finite_float, nonzero_float, parse_solver


def add_parser(sub):
    p = sub.add_parser("solve", help="solve a point force or force dipole at the origin")
    p.add_argument("network", help="network .npz written by 'femnet network'")
    p.add_argument("--load", choices=["monopole", "dipole"], default="monopole")
    p.add_argument("--angle", type=finite_float, default=0.0,
                   help="monopole force angle in degrees to the first filament at the origin")
    p.add_argument("--f", type=nonzero_float, default=1.0, help="monopole force magnitude (default 1)")
    p.add_argument("--delta", type=nonzero_float, default=1.0, help="dipole shift (default 1; linear)")
    p.add_argument("--solver", default="cholmod",
                   help="cholmod (default) | cholespy | superlu | amg[:tol=..,maxiter=..]")
    p.add_argument("--midpoints", action="store_true",
                   help="keep explicit midpoint nodes in the system (default: condensed)")
    p.add_argument("-o", "--output", default="sol.npz")
    p.add_argument("--vtu", help="also write a VTU file (line cells) for ParaView/pyvista")
    return p


def run(args):
    from femnet.frame.energy import midpoint_displacement
    from femnet.frame.dofs import make_dofs
    from femnet.frame.response import solve_loads
    from femnet.guard import check_memory
    from femnet.io.npz import load_network, save_solution

    for opt, path in (("-o", args.output), ("--vtu", args.vtu)):
        check_output(path, opt)
    net = load_network(args.network)
    solver = parse_solver(args.solver)
    check_memory(make_dofs(net, midpoints=args.midpoints).n_dof, solver,
                 what=f"solving {args.network}")
    opts = {"angle": args.angle, "f": args.f} if args.load == "monopole" else {"delta": args.delta}
    (sol,) = solve_loads(net, [(args.load, opts)], solver=solver,
                         midpoints=args.midpoints)
    mid = midpoint_displacement(net, sol.dofs, sol.x, sol.load)
    save_solution(args.output, net, sol, mid)
    if args.vtu:
        from femnet.io.vtu import write_vtu
        write_vtu(args.vtu, net, sol.displacement, sol.stretch_energy, sol.bend_energy)
    u0 = sol.displacement[net.origin]
    print(f"{sol.load.name}: u(origin) = ({u0[0]:.6g}, {u0[1]:.6g}), energy {sol.energy:.6g} "
          f"(stretching fraction {sol.stretch_energy.sum() / sol.energy:.3f}); "
          f"{sol.info.summary()} -> {args.output}")
    return 0
