"""Arguments shared by subcommands that generate networks."""

from femnet.errors import FemnetError


def add_network_args(p, R=True):
    """``--L-over-lc``, ``--lambda-over-L`` | ``--l-b``, ``--L``, ``--R``, ``--min-segment``."""
    p.add_argument("--L-over-lc", type=float, default=29.1, dest="L_over_lc",
                   help="density: filament length over mean crosslink spacing (default 29.1)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--lambda-over-L", type=float, dest="lambda_over_L",
                   help="nonaffinity length lambda/L, lambda = l_c (l_c/l_b)^(1/3) (default 0.191)")
    g.add_argument("--l-b", type=float, dest="l_b",
                   help="bending length sqrt(kappa/mu), in the unit of L")
    p.add_argument("--L", type=float, default=1.0, help="filament length (default 1)")
    if R:
        p.add_argument("--R", type=float, default=1.0, help="wall radius (default 1 = L)")
    p.add_argument("--min-segment", type=float, default=None, dest="min_segment",
                   help="contract segments shorter than this fraction of l_c (default 1e-3)")


def stiffness_kwargs(args):
    """``dict(l_b=...)`` or ``dict(lam=...)`` (lambda given in units of L)."""
    if args.l_b is not None:
        return {"l_b": args.l_b}
    lam_L = 0.191 if args.lambda_over_L is None else args.lambda_over_L
    if not lam_L > 0:
        raise FemnetError(f"--lambda-over-L must be positive (got {lam_L})")
    return {"lam": lam_L * args.L}


def network_kwargs(args):
    kw = dict(L_over_lc=args.L_over_lc, L=args.L, **stiffness_kwargs(args))
    if getattr(args, "R", None) is not None:
        kw["R"] = args.R
    if args.min_segment is not None:
        kw["min_segment"] = args.min_segment
    return kw


def parse_solver(text):
    """``cholmod`` / ``superlu`` / ``amg`` / ``amg:tol=1e-8,maxiter=100``."""
    name, _, rest = text.partition(":")
    opts = {}
    for item in filter(None, rest.split(",")):
        k, _, v = item.partition("=")
        try:
            opts[k] = int(v) if v.isdigit() else float(v)
        except ValueError:
            raise FemnetError(f"bad solver option {item!r}") from None
    return name, opts
