"""``femnet network``: generate one disc network and save it as ``.npz``."""

from femnet.cli.common import add_network_args, check_output, guard_disc, network_kwargs, seed_int


def add_parser(sub):
    p = sub.add_parser("network", help="generate a pruned Mikado disc network (.npz)")
    add_network_args(p)
    p.add_argument("--seed", type=seed_int, default=0, help="random seed (default 0)")
    p.add_argument("-o", "--output", default="net.npz", help="output file (default net.npz)")
    return p


def run(args):
    check_output(args.output)      # first: before any import or work
    from femnet.io.npz import save_network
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
