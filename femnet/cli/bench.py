"""``femnet bench``: run-time-against-error benchmarks (see docs/performance.md)."""

from femnet.cli.common import positive_float, positive_int, refuse_unused


def add_parser(sub):
    p = sub.add_parser("bench", help="benchmarks: time per stage, solvers, thresholds, scaling, stability")
    p.add_argument("what", nargs="*", default=["pipeline"],
                   help="pipeline | solvers | threshold | midpoints | scaling | stress | ordering | "
                        f"targets | problem | greens | nonlinear | nonlinear-study (the nine shear "
                        f"points of docs/nonlinear.md, ~30 min; not in all) | minimisers | all ({ALL_TAKES}); "
                        "each prints its wall time on stderr")
    p.add_argument("--R", type=positive_float, default=None,
                   help="disc radius for pipeline/solvers/threshold/midpoints (default 1)")
    p.add_argument("--radii", type=positive_float, nargs="+", default=None, metavar="R",
                   help="disc radii for scaling/ordering (default: scaling 1 2 3 5 7 10, "
                        "ordering 1 2 3 5)")
    p.add_argument("-n", type=positive_int, default=None,
                   help="networks per case (pipeline, solvers, threshold, midpoints, greens)")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    return p


#: the benchmarks on one disc of radius --R
DISC_CASES = {"pipeline", "solvers", "threshold", "midpoints"}
#: how long ``femnet bench all`` ran (AMD EPYC, 2 cores shared with other work, load 4-5)
ALL_TAKES = "25 minutes on 2 busy cores, 18 of them the minimisers and 4 the solvers"


def run(args):
    import json
    import sys
    import time

    from femnet.bench.cases import CASES
    from femnet.bench.reference import REF
    from femnet.errors import FemnetError
    from femnet.cli.common import check_memory
    from femnet.guard import disc_dofs

    if args.radii and not all(r > 0 for r in args.radii):
        raise FemnetError(f"--radii must be positive (got {args.radii})")
    # (all: every benchmark but the long study of the shear points, which is asked for by name)
    names = [n for n in CASES if n != "nonlinear-study"] if "all" in args.what else args.what
    for name in names:
        if name not in CASES:
            raise FemnetError(f"unknown benchmark {name!r} (choose {', '.join(CASES)} or all)")
    disc = set(names) & DISC_CASES
    refuse_unused(args, "applies only to " + ", ".join(sorted(DISC_CASES)), not disc, R="--R")
    refuse_unused(args, "applies only to scaling, ordering",
                  not set(names) & {"scaling", "ordering"}, radii="--radii")
    refuse_unused(args, "applies only to " + ", ".join(sorted(DISC_CASES | {"greens"})),
                  not set(names) & (DISC_CASES | {"greens"}), n="-n")
    if args.R is None:
        args.R = 1.0
    if disc:
        check_memory(disc_dofs(REF["L_over_lc"], args.R), "cholmod",
                     what=f"benchmarks at R = {args.R:g} L", ways=["a smaller --R"])
    if "all" in args.what:
        print(f"# femnet bench all: {len(names)} benchmarks, about {ALL_TAKES}", file=sys.stderr)
    out = {}
    for name in names:
        t0 = time.perf_counter()
        kw = {}
        if name == "greens" and args.n:
            kw["n"] = args.n
        if name in DISC_CASES:
            kw["R"] = args.R
            if args.n:
                kw["n"] = args.n
        if name in ("scaling", "ordering") and args.radii:
            kw["radii"] = tuple(r if r != int(r) else int(r) for r in args.radii)
        out[name] = CASES[name](**kw)
        if not args.json:
            print_table(name, out[name])
        print(f"# {name}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    if args.json:
        print(json.dumps(out, indent=1, default=float))
    return 0


def print_table(name, rows):
    """Print benchmark ``rows`` (dicts) as a Markdown table under ``## name``
    (columns: every key in order of appearance; floats to 3 digits)."""
    import numpy as np
    print(f"\n## {name}")
    keys = list(dict.fromkeys(k for r in rows for k in r))
    print("| " + " | ".join(keys) + " |")
    print("|" + "---|" * len(keys))
    for r in rows:
        cells = []
        for k in keys:
            v = r.get(k, "")
            if isinstance(v, (float, np.floating)):
                v = f"{v:.3g}"
            cells.append(str(v))
        print("| " + " | ".join(cells) + " |")
