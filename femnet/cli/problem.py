"""``femnet problem``: build a problem file from fibre traces or a generated network."""

from femnet.cli.common import check_outputs, finite_float, nonnegative_float, positive_float


#: the flags of the library's arguments (:meth:`femnet.errors.FemnetError.worded`)
FLAGS = {"kappa": "--kappa", "keep_ends": "--keep-ends", "capture": "--capture", "kappa_t": "--kappa-t",
         "box": "--box", "mu": "--mu"}


def add_parser(sub):
    p = sub.add_parser("problem", help="write a problem file from fibres (CSV, CT-FIRE) or a network")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--fibres", metavar="FIBRES",
                     help="CSV of straight fibres (x0,y0,x1,y1) or polylines (fibre,x,y), "
                          "or a CT-FIRE ctFIREout_*.mat; with --capture a 3D CSV "
                          "(x0,y0,z0,x1,y1,z1 or fibre,x,y,z)")
    src.add_argument("--network", metavar="NET.npz", help="a network written by 'femnet network'")
    p.add_argument("--box", type=positive_float, nargs="+", metavar="W",
                   help="periodic box WX WY (WZ for 3D tables): crossings, or with --capture "
                        "closest approaches, by minimum image")
    p.add_argument("--crosslinks", choices=["hinged", "welded", "spring"], default=None,
                   help="every crosslink's kind (default: hinged; with --network: the network's "
                        "own, hinged for generated networks)")
    p.add_argument("--k-theta", type=nonnegative_float, default=None, dest="k_theta",
                   help="rotational spring constant of spring crosslinks (with --crosslinks spring)")
    p.add_argument("--mu", type=positive_float, default=None,
                   help="fibre stretching modulus (default 1; with --network: the network's)")
    p.add_argument("--kappa", type=positive_float, default=None,
                   help="fibre bending modulus (default: mu (1e-2 x mean fibre length)^2; with "
                        "--network: the network's)")
    p.add_argument("--capture", type=positive_float, default=None, metavar="D",
                   help="3D tables: crosslink fibres that come within D of each other, at one node "
                        "midway between their closest points (docs/3d.md); needed for 3D tables")
    p.add_argument("--kappa-t", type=positive_float, default=None, dest="kappa_t",
                   help="3D tables: fibre torsion modulus (default kappa / (1 + 1/2))")
    p.add_argument("--keep-ends", action="store_true", dest="keep_ends",
                   help="keep dangling fibre ends and fibres with fewer than two crosslinks")
    p.add_argument("--force", type=finite_float, nargs=2, metavar=("FX", "FY"),
                   help="--network only: a point force on the origin crosslink")
    p.add_argument("--dipole", type=finite_float, default=None, metavar="DELTA",
                   help="--network only: a motor dipole at the origin crosslink (its first "
                        "filament's image shifted by DELTA, as 'femnet solve --load dipole')")
    p.add_argument("-o", "--output", required=True, help="problem .json to write")
    return p


def run(args):
    from femnet.errors import FemnetError
    from femnet.io.problemfile import write_problem

    check_outputs([("-o", args.output)], [("--fibres", args.fibres), ("--network", args.network)])
    if args.crosslinks == "spring" and args.k_theta is None:
        raise FemnetError("--crosslinks spring needs --k-theta")
    if args.k_theta is not None and args.crosslinks != "spring":
        raise FemnetError("--k-theta applies to --crosslinks spring only")
    if args.network and (args.box or args.keep_ends):
        raise FemnetError("--box and --keep-ends apply to --fibres, not --network")
    for flag, value in (("--force", args.force), ("--dipole", args.dipole)):
        if args.fibres and value is not None:
            raise FemnetError(f"{flag} applies to --network (the origin crosslink)")
    for flag, value in (("--capture", args.capture), ("--kappa-t", args.kappa_t)):
        if args.network and value is not None:
            raise FemnetError(f"{flag} applies to 3D fibre tables (--fibres), not --network")
    if args.kappa_t is not None and args.capture is None:
        raise FemnetError("--kappa-t applies to 3D tables (read with --capture)")
    if args.box is not None and len(args.box) != (2 if args.capture is None else 3):
        raise FemnetError(f"--box: expected {'two sides WX WY' if args.capture is None else 'three sides WX WY WZ (a 3D table, --capture)'}, "
                          f"got {len(args.box)}")
    if args.network:
        from femnet.io.npz import load_network
        from femnet.problem.convert import network_to_problem
        prob = network_to_problem(load_network(args.network), force=args.force,
                                  dipole=args.dipole, joint=args.crosslinks, k_theta=args.k_theta, mu=args.mu,
                                  kappa=args.kappa)
    else:
        prob = _from_fibres(args)
    from femnet.problem.linear import check_scales
    try:
        check_scales(prob)                      # nothing written that femnet solve refuses
    except FemnetError as exc:
        raise FemnetError(f"{args.output} not written: {exc}") from None
    write_problem(args.output, prob)
    over = prob.metadata.get("overrides", {})
    if over:
        print("note: the network's own values replaced by "
              + ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                          for k, v in over.items()))
    from femnet.problem.model import crosslink_nodes
    xl = int(crosslink_nodes(prob).sum())
    dropped = prob.metadata.get("n_nonwrapping_clusters_removed", 0)
    if dropped:
        print(f"note: removed {dropped} clusters that do not wrap the periodic box (floppy)")
    merged = prob.metadata.get("n_coincident_points_merged", 0)
    if merged:
        print(f"note: merged {merged} coincident points into the nodes they coincide with "
              f"(three or more fibres through one point, fibres ending on a crossing or "
              f"sharing an endpoint)")
    overlaps = prob.metadata.get("n_overlapping_fibre_pairs", 0)
    if overlaps:
        joined = ("crosslinked once, where the capture search puts them" if prob.dim == 3
                  else "joined only where their points coincide or they cross")
        print(f"note: {overlaps} pairs of fibres run along one another over part of their "
              f"length; kept as given ({joined})")
    print(f"{prob.n_nodes} nodes ({xl} crosslinks), {prob.n_segments} segments, "
          f"{prob.n_fibres} fibres -> {args.output}")
    return 0


def _from_fibres(args):
    """The problem of ``--fibres``: 2D (crossings) or, with ``--capture``, 3D (proximity)."""
    from femnet.errors import FemnetError
    from femnet.io.fibres import read_fibres
    from femnet.problem.fibres import problem_from_fibres
    dim = 2 if args.capture is None else 3
    try:
        polylines, names = read_fibres(args.fibres, names=True, dim=dim)
    except FemnetError as exc:
        if dim == 2 and str(exc).endswith("got 6"):
            raise FemnetError(f"{exc}: a 3D table (x0,y0,z0,x1,y1,z1) needs --capture D") from None
        raise
    common = dict(mu=1.0 if args.mu is None else args.mu, kappa=args.kappa,
                  joint=args.crosslinks or "hinged", k_theta=args.k_theta or 0.0,
                  keep_ends=args.keep_ends, names=names)
    try:
        if dim == 3:
            from femnet.problem.fibres3d import problem_from_fibres3d
            return problem_from_fibres3d(polylines, args.capture, kappa_t=args.kappa_t, box=args.box, **common)
        return problem_from_fibres(polylines, box=args.box, **common)
    except FemnetError as exc:   # name the file
        raise exc.prefixed(f"{args.fibres}: ") from None
