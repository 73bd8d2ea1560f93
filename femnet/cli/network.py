"""``femnet network``: generate one network and save it as ``.npz``.

2D (default): the paper's pruned Mikado disc.  ``--dim 3``: a periodic box of
random rods crosslinked within a capture distance
(:func:`femnet.network.rods3d.make_rod_network`), or with ``--lattice`` a
simple-cubic / FCC lattice with bond dilution
(:mod:`femnet.network.lattice3d`).
"""

from femnet.cli.common import (add_network_args, check_length, check_output, guard_disc, network_kwargs,
                               positive_float, positive_int, refuse_unused, seed_int)


def add_parser(sub):
    p = sub.add_parser("network", help="generate a pruned Mikado disc network, or a 3D network (.npz)")
    add_network_args(p)
    p.add_argument("--seed", type=seed_int, default=0, help="random seed (default 0)")
    p.add_argument("--dim", type=int, choices=[2, 3], default=2,
                   help="2: Mikado disc (default); 3: periodic 3D network (docs/3d.md)")
    p.add_argument("--box", type=positive_float, nargs="+", metavar="SIDE", default=None,
                   help="--dim 3: periodic box side(s) in units of L (one for a cube, or three; "
                        "default 3)")
    p.add_argument("--capture", type=positive_float, default=None,
                   help="--dim 3 rods: crosslink distance D (default 0.05 l_c)")
    p.add_argument("--lattice", choices=["sc", "fcc"], default=None,
                   help="--dim 3: a simple-cubic or FCC lattice instead of random rods")
    p.add_argument("--cells", type=positive_int, default=None,
                   help="--lattice: cells per side (default 4)")
    p.add_argument("--bond-p", type=positive_float, default=None, dest="bond_p",
                   help="--lattice: probability of keeping each bond (default 1: undiluted)")
    p.add_argument("--crosslinks", choices=["hinged", "welded"], default=None,
                   help="--lattice: every site hinged (ball joints: a central-force network, "
                        "default) or welded (bending acts; a simple-cubic lattice then resists shear)")
    p.add_argument("-o", "--output", default="net.npz", help="output file (default net.npz)")
    p.set_defaults(L_over_lc=None)        # 29.1 where it applies (not to a lattice): told apart from given
    return p


def run(args):
    check_output(args.output)      # first: before any import or work
    from femnet.io.npz import save_network
    refuse_unused(args, "needs --lattice", not args.lattice, cells="--cells", bond_p="--bond-p",
                  crosslinks="--crosslinks")
    if args.lattice and args.dim == 3:
        refuse_unused(args, "applies to random rods, not --lattice (bonds of length --L, "
                      "bending length --l-b)", True, L_over_lc="--L-over-lc",
                      lambda_over_L="--lambda-over-L", min_segment="--min-segment")
    elif args.L_over_lc is None:
        args.L_over_lc = 29.1
    if args.dim == 3:
        return _run_3d(args, save_network)
    refuse_unused(args, "needs --dim 3", True, box="--box", capture="--capture",
                  lattice="--lattice")
    from femnet.network import make_disc_network

    # generating holds the network and its crossings, O(dofs) like an AMG solve
    guard_disc(args, solver="amg", ways=["a smaller --R or --L-over-lc"],
               what=f"generating a disc of R = {args.R:g} L at L/l_c = {args.L_over_lc:g}")
    net = make_disc_network(seed=args.seed, **network_kwargs(args))
    save_network(args.output, net)
    print(f"network: {net.n_nodes} nodes ({int(net.boundary.sum())} on the wall), "
          f"{net.n_segments} segments, measured L/l_c = {net.L / net.l_c:.2f}, "
          f"l_b = {net.l_b:.3g}, lambda/L = {net.lam / net.L:.3g}, "
          f"{net.n_contracted} short segments contracted -> {args.output}")
    return 0


def _run_3d(args, save_network):
    from femnet.errors import FemnetError
    if args.R != 1.0:
        raise FemnetError("--R applies to 2D discs; a 3D network is periodic (--box)")
    if args.lattice:
        refuse_unused(args, "applies to random rods, not --lattice", True, box="--box",
                      capture="--capture")
        check_length(args)
        cells, bond_p = args.cells or 4, 1.0 if args.bond_p is None else args.bond_p
        if not bond_p <= 1:
            raise FemnetError(f"argument --bond-p: expected a probability in (0, 1], got {bond_p:g}")
        from femnet.guard import check_bytes, lattice_generation_bytes
        from femnet.network import fcc, simple_cubic
        check_bytes(lattice_generation_bytes(args.lattice, cells),
                    f"a {args.lattice} lattice of {cells}^3 cells", ["fewer --cells"])
        l_b = 1.0 if args.l_b is None else args.l_b
        net = (simple_cubic if args.lattice == "sc" else fcc)(
            cells, a=args.L, l_b=l_b, p=bond_p, seed=args.seed)
        net.crosslinks = args.crosslinks or "hinged"
        what = (f"{args.lattice} lattice, {cells}^3 cells, bonds kept with p = {bond_p:g}, "
                f"{net.crosslinks} joints")
    else:
        from femnet.network import make_rod_network
        box = args.box or [3.0]
        if len(box) not in (1, 3):
            raise FemnetError(f"argument --box: expected one side or three, got {len(box)}")
        kw = network_kwargs(args)
        kw.pop("R", None)
        from femnet.guard import check_bytes, rods_generation_bytes
        side = box * (3 // len(box))
        check_bytes(rods_generation_bytes(kw["L_over_lc"], side, args.L, args.capture),
                    f"random rods in a box {' x '.join(f'{w:g}' for w in side)} at L/l_c = {kw['L_over_lc']:g}",
                    ["a smaller --box or --L-over-lc", "a larger --capture"])
        net = make_rod_network(kw.pop("L_over_lc"), side, args.seed,
                               capture=args.capture, **kw)
        what = (f"random rods, measured L/l_c = {net.L / net.l_c:.2f}, capture "
                f"{net.capture:.3g}, lambda/L = {net.lam / net.L:.3g}")
    save_network(args.output, net)
    print(f"network (3D, periodic box {' x '.join(f'{w:g}' for w in net.box)}): {net.n_nodes} "
          f"nodes, {net.n_segments} segments, {len(net.filament_tangent)} fibres; {what} "
          f"-> {args.output}")
    return 0
