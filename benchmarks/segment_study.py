"""Elements per segment of the shear curves: the convergence study of docs/nonlinear.md (issue 19).

One curve per call, saved as ``OUT/s_{L/l_c}_{lambda/L}_{box}_{seed}_{K}.npz``::

    OMP_NUM_THREADS=1 python benchmarks/segment_study.py run 15 0.191 2.5 1 4 -o study
    OMP_NUM_THREADS=1 python benchmarks/segment_study.py run 15 0.191 2.5 1 auto -o study

(``K`` an integer or ``auto``; 12 geometric steps from 1e-3 to 0.3.)  The
element before issue 19 is run from a checkout of that commit (ea3c0b0, no
``segment_elements``)::

    PYTHONPATH=/path/to/ea3c0b0 python benchmarks/segment_study.py run 15 0.191 2.5 1 old -o study

and the table of every point with an 8-element reference (or, where the 8-element
curve was not run, against 4 elements, marked "vs 4")::

    python benchmarks/segment_study.py table -o study

or, for the points with 4, 8 and 16 elements, every curve against the limit
extrapolated from those three (:func:`limit`)::

    python benchmarks/segment_study.py limit -o study
"""

import argparse
import glob
import os
import time

import numpy as np

STRAINS = dict(strain_max=0.3, steps=12, spacing="log", log_from=1e-3)
ORDER = ("old", "1", "2", "3", "4", "6", "auto", "8", "12", "16")


def run(args):
    from femnet.nonlinear.shear import shear_run, strain_steps
    strains = strain_steps(**STRAINS)
    kw = {} if args.K == "old" else {"segment_elements": args.K if args.K == "auto" else int(args.K)}
    t = time.process_time()
    r = shear_run(args.L_over_lc, (args.box, args.box), args.seed, strains, lam=args.lam, **kw)
    cpu = time.process_time() - t
    os.makedirs(args.out, exist_ok=True)
    out = os.path.join(args.out, f"s_{args.L_over_lc}_{args.lam}_{args.box}_{args.seed}_{args.K}.npz")
    np.savez(out, strain=strains, cpu=cpu, n_dof=r.n_dof, status=r.status, reason=r.reason,
             its=r.iterations if r.iterations is not None else [], **r.values)
    print(out, r.status, r.n_dof, f"cpu {cpu:.1f} s", r.reason[:80], flush=True)


def table(args):
    from femnet.bench.nonlinear import QUANTITIES, curve_errors
    print("| L/l_c | lambda/L | box | elements | dofs | CPU s | / old 1-element | "
          + " | ".join(QUANTITIES) + " |")
    print("|---" * (7 + len(QUANTITIES)) + "|")
    ratios = {}
    stems = sorted({f.rsplit("_", 1)[0] for f in glob.glob(os.path.join(args.out, "s_*_*.npz"))})
    for stem in stems:
        ref_tag = "8" if os.path.exists(stem + "_8.npz") else "4"
        if not os.path.exists(f"{stem}_{ref_tag}.npz"):
            continue
        _, lc, lam, box, seed = os.path.basename(stem).split("_")
        ref = np.load(f"{stem}_{ref_tag}.npz")
        if str(ref["status"]) != "ok":            # no reference: the statuses only
            for tag in ORDER:
                if os.path.exists(f"{stem}_{tag}.npz"):
                    d = np.load(f"{stem}_{tag}.npz")
                    print(f"| {lc} | {lam} | {box} | {tag} | {int(d['n_dof'])} | | | {d['status']}"
                          f"{': ' + str(d['reason'])[:70] if str(d['status']) != 'ok' else ''} |")
            continue
        t_old = float(np.load(stem + "_old.npz")["cpu"]) if os.path.exists(stem + "_old.npz") else np.nan
        for tag in ORDER:
            if not os.path.exists(f"{stem}_{tag}.npz"):
                continue
            d = np.load(f"{stem}_{tag}.npz")
            name = "1 (before: string element)" if tag == "old" else tag
            if ref_tag != "8":
                name += f" (vs {ref_tag})"
            if str(d["status"]) != "ok":
                print(f"| {lc} | {lam} | {box} | {name} | | | | {d['status']}: {str(d['reason'])[:60]} |")
                continue
            e = curve_errors(d, ref, ref["strain"])
            ratios.setdefault(tag, []).append(float(d["cpu"]) / t_old)
            print(f"| {lc} | {lam} | {box} | {name} | {int(d['n_dof'])} | {float(d['cpu']):.1f} | "
                  f"{float(d['cpu']) / t_old:.2f} | " + " | ".join(f"{100 * e[k]:.2f}" for k in QUANTITIES) + " |")
    print("\nmedian CPU over the old one-element curve: "
          + ", ".join(f"{k} {np.median(v):.2f}" for k, v in ratios.items()))


def limit(curves):
    """Richardson limit of each quantity of the curves with 4, 8 and 16 elements
    (``curves[K]``: dicts of per-strain arrays): per strain, the observed rate ``p =
    log2(|q4 - q8| / |q8 - q16|)``, clipped to [1, 4] (4 where the differences
    vanish), and ``q16 + (q16 - q8) / (2^p - 1)``.  Returns ``(limit, rates)``, dicts
    by quantity."""
    from femnet.bench.nonlinear import QUANTITIES
    out, rates = {}, {}
    for k in QUANTITIES:
        a, b, c = (np.asarray(curves[K][k], float) for K in ("4", "8", "16"))
        with np.errstate(divide="ignore", invalid="ignore"):
            p = np.log2(np.abs(a - b) / np.abs(b - c))
        rates[k] = p
        p = np.clip(np.nan_to_num(p, nan=4.0, posinf=4.0, neginf=1.0), 1.0, 4.0)
        out[k] = c + (c - b) / (2.0 ** p - 1.0)
    return out, rates


def limit_table(args):
    from femnet.bench.nonlinear import QUANTITIES, curve_errors
    stems = sorted({f.rsplit("_", 1)[0] for f in glob.glob(os.path.join(args.out, "s_*_16.npz"))})
    for stem in stems:
        if not all(os.path.exists(f"{stem}_{K}.npz") for K in ("4", "8")):
            continue
        tags = {f.rsplit("_", 1)[1][:-4] for f in glob.glob(f"{stem}_*.npz")}
        tags = [t for t in ORDER if t in tags] + sorted(tags - set(ORDER))     # e.g. other auto runs
        curves = {tag: np.load(f"{stem}_{tag}.npz") for tag in tags}
        lim, rates = limit(curves)
        g = curves["16"]["strain"]
        print(f"\n{os.path.basename(stem)}: observed rates 4/8/16 per strain")
        for k in QUANTITIES:
            print(f"  {k}: " + " ".join(f"{v:.1f}" for v in rates[k][1:]))
        print("| elements | dofs | CPU s | " + " | ".join(QUANTITIES) + " |")
        print("|---" * (3 + len(QUANTITIES)) + "|")
        for tag, d in curves.items():
            if str(d["status"]) != "ok":
                continue
            e = curve_errors(d, lim, g)
            print(f"| {tag} | {int(d['n_dof'])} | {float(d['cpu']):.1f} | "
                  + " | ".join(f"{100 * e[k]:.2f}" for k in QUANTITIES) + " |")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("L_over_lc", type=float)
    r.add_argument("lam", type=float)
    r.add_argument("box", type=float)
    r.add_argument("seed", type=int)
    r.add_argument("K", help="elements per segment, auto, or old (with the ea3c0b0 checkout)")
    r.add_argument("-o", "--out", default="study")
    for name in ("table", "limit"):
        sub.add_parser(name).add_argument("-o", "--out", default="study")
    args = p.parse_args(argv)
    {"run": run, "table": table, "limit": limit_table}[args.cmd](args)


if __name__ == "__main__":
    main()
