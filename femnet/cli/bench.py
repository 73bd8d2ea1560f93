"""``femnet bench``: run-time-against-error benchmarks (see docs/performance.md)."""


def add_parser(sub):
    p = sub.add_parser("bench", help="benchmarks: time per stage, solvers, thresholds, scaling, stability")
    p.add_argument("what", nargs="*", default=["pipeline"],
                   help="pipeline | solvers | threshold | midpoints | scaling | stress | greens | all")
    p.add_argument("--R", type=float, default=1.0, help="disc radius for pipeline/solvers/threshold")
    p.add_argument("-n", type=int, default=None, help="networks per case")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    return p


def run(args):
    import json

    from femnet.bench.cases import CASES
    from femnet.errors import FemnetError

    names = list(CASES) if "all" in args.what else args.what
    for name in names:
        if name not in CASES:
            raise FemnetError(f"unknown benchmark {name!r} (choose {', '.join(CASES)} or all)")
    out = {}
    for name in names:
        kw = {}
        if name == "greens" and args.n:
            kw["n"] = args.n
        if name in ("pipeline", "solvers", "threshold", "midpoints"):
            kw["R"] = args.R
            if args.n:
                kw["n"] = args.n
        out[name] = CASES[name](**kw)
        if not args.json:
            _table(name, out[name])
    if args.json:
        print(json.dumps(out, indent=1, default=float))
    return 0


def _table(name, rows):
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
