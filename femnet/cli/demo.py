"""``femnet demo``: the README's main job on a built-in default.

One network at the paper's reference point (L/l_c = 29.1, lambda/L = 0.191,
R = L), a point force perpendicular to a filament at the origin and the motor
dipole, a printed summary and a picture of the displacement field.
"""

from femnet.cli.common import check_output, seed_int


def add_parser(sub):
    p = sub.add_parser("demo", help="small default run: one network, point force and dipole, a picture")
    p.add_argument("--seed", type=seed_int, default=1, help="random seed (default 1)")
    p.add_argument("-o", "--output", default="femnet-demo.png", help="picture (PNG)")
    return p


def run(args):
    check_output(args.output)      # first: before any import or work
    import time

    import numpy as np

    from femnet.frame.response import solve
    from femnet.network import make_disc_network

    t0 = time.perf_counter()
    net = make_disc_network(29.1, R=1.0, seed=args.seed, lam=0.191)
    t1 = time.perf_counter()
    mono, dip = solve(net, [("monopole", {"angle": 90}), ("dipole", {})])
    t2 = time.perf_counter()
    print(f"network: L/l_c = 29.1 (measured {net.L / net.l_c:.2f}), lambda/L = {net.lam:.3f}, "
          f"l_b/L = {net.l_b:.2e}, R = L; {net.n_nodes} nodes, {net.n_segments} segments "
          f"[{(t1 - t0) * 1e3:.0f} ms]")
    for sol in (mono, dip):
        u0 = np.hypot(*sol.displacement[net.origin])
        print(f"{sol.load.name:>12}: |u(origin)| = {u0:.4g}, energy = {sol.energy:.4g}, "
              f"stretching fraction = {sol.stretch_energy.sum() / sol.energy:.3f}, "
              f"residual = {np.max(sol.info.residual):.1e}")
    print(f"solve (both loads, one factorization): {(t2 - t1) * 1e3:.0f} ms")
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("matplotlib not installed: pip install 'femnet[plot]' for the picture")
        return 0
    from femnet.plot.network import plot_demo
    plot_demo(net, mono.displacement, mono.load.force[net.origin], args.output,
              title="unit point force perpendicular to a filament at the origin; "
                    f"L/l_c = 29.1, lambda/L = 0.191, R = L, seed {args.seed}")
    print(f"picture -> {args.output}")
    return 0
