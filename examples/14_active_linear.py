"""Cells pulling on networks, linear regime (issue 33; docs/active.md): the transmission
A = tr D / tr P of force pairs, cells and inclusions per lambda/L and load kind, and A against
the pair's length from every chord of the networks at once (Betti: a pair's A is its chord's
strain under a unit isotropic boundary strain).

    python examples/14_active_linear.py                 # run what is missing, then table and figures
    python examples/14_active_linear.py --no-run        # from existing runs
    python examples/14_active_linear.py --discs 4 --boxes 2 --chords 2 --runs /tmp/a --out /tmp/f   # tiny

Each run is one resumable command line (rerunning continues or extends it):

    femnet active --L-over-lc 29.1 --lambda-over-L LAM --R 1 -n 1000 --seed 1 \\
        --kinds bond cross random cell inclusion --forces 1e-3 --workers 2 -q -o runs/active_disc_lamLAM.h5
    femnet active --L-over-lc 29.1 --lambda-over-L LAM --box 3 -n 200 --seed 1 \\
        --kinds bond cross random cell inclusion --forces 1e-3 --workers 2 -q -o runs/active_box_lamLAM.h5

Writes to ``--out``: ``active_linear.csv`` (the ensemble tables), ``active_chords.csv``
(A against chord length), ``active_linear_summary.json`` and the figures
``active_A_by_kind.png``, ``active_A_histograms.png``, ``active_chord_transmission.png``;
markdown tables on stdout.
"""

import argparse
import json
import os
import subprocess
import sys

import numpy as np

LAMS = (0.089, 0.191, 0.412)
KINDS = ("bond", "cross", "random", "cell", "inclusion")
HERE = os.path.dirname(os.path.abspath(__file__))
#: chords of up to this many segments; log bins of chord length (units of L)
MAX_SPAN = 24
EDGES = np.geomspace(0.01, 0.6, 13)


def run(kind, lam, n, a):
    geo = ["--R", "1"] if kind == "disc" else ["--box", "3"]
    env = dict(os.environ, PYTHONPATH=os.path.dirname(HERE) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    subprocess.run([sys.executable, "-m", "femnet", "active", "--L-over-lc", "29.1", "--lambda-over-L",
                    str(lam), *geo, "-n", str(n), "--seed", "1", "--kinds", *KINDS, "--forces", "1e-3", "--workers",
                    str(a.workers), "-q", "-o", path(a, kind, lam)], check=True, env=env,
                   stdout=subprocess.DEVNULL)


def path(a, kind, lam):
    return os.path.join(a.runs, f"active_{kind}_lam{lam:g}.h5")


def chords(params, n):
    """Per network, the mean chord strain under the unit isotropic strain in each length
    bin (NaN where a network has none): (n, bins)."""
    from femnet.active.study import UNIT_STRAINS, make_network, strained
    from femnet.analysis.active import chord_strains
    from femnet.problem.convert import network_to_problem
    from femnet.problem.linear import solve_variants
    out = np.full((n, len(EDGES) - 1), np.nan)
    for i in range(n):
        p = network_to_problem(make_network(params, i))
        xx, yy, _ = strained(p)
        iso = p.with_loads(prescribed=xx.prescribed + yy.prescribed) if p.box is None else \
            p.with_loads(strain=UNIT_STRAINS[0] + UNIT_STRAINS[1])
        (s,) = solve_variants(p, [iso], (params["solver"], {}))
        region = params["place_radius"] * params["R"] if p.box is None else None
        length, eps = chord_strains(s, MAX_SPAN, np.zeros(2), region)
        k = np.searchsorted(EDGES, length) - 1
        ok = (k >= 0) & (k < len(EDGES) - 1)
        cnt = np.bincount(k[ok], minlength=len(EDGES) - 1)
        tot = np.bincount(k[ok], eps[ok], minlength=len(EDGES) - 1)
        out[i] = np.where(cnt > 0, tot / np.maximum(cnt, 1), np.nan)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", default=os.path.join(os.path.dirname(HERE), "runs"))
    ap.add_argument("--out", default=os.path.join(os.path.dirname(HERE), "docs", "figures"))
    ap.add_argument("--discs", type=int, default=1000, help="disc networks per lambda")
    ap.add_argument("--boxes", type=int, default=200, help="periodic networks per lambda")
    ap.add_argument("--chords", type=int, default=200, help="disc networks per lambda for A(length)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-run", action="store_true")
    a = ap.parse_args()
    os.makedirs(a.runs, exist_ok=True)
    os.makedirs(a.out, exist_ok=True)
    from femnet.active.store import COLUMNS, ActiveStore
    from femnet.ensemble.store import derived_constants
    from femnet.plot.active import amplification_by_kind, amplification_histograms
    from femnet.plot.figure import pyplot, save_figure
    stores = {}
    for kind, n in (("disc", a.discs), ("box", a.boxes)):
        for lam in LAMS:
            if not a.no_run:
                run(kind, lam, n, a)
            stores[kind, lam] = ActiveStore.load(path(a, kind, lam))
    rows, summary = [], {}
    print("| geometry | lambda/L | kind | n | A (mean ± se) | median A | sum tr D / sum tr P | "
          "abs dev D / abs dev P | angle (deg) | decay exponent | stretching fraction |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for (geo, lam), s in stores.items():
        t = s.summary()
        for r in t[(t[:, 1] == 0)]:                      # contractile (extensile: the same, linear)
            kind = s.params["kinds"][int(r[0])]
            d = {c: float(r[k]) for k, c in enumerate(COLUMNS)}
            d.update(kind=kind, sign="contractile", geometry=geo, lam=lam)
            rows.append(d)
            summary[f"{geo}_{lam:g}_{kind}"] = {k: d[k] for k in ("n", "A", "A_se", "A_median", "A_ratio",
                                                                "dev_ratio", "dev_ratio_se")}
            print(f"| {geo} | {lam:g} | {kind} | {int(d['n'])} | {d['A']:.3f} ± {d['A_se']:.3f} | "
                  f"{d['A_median']:.3f} | {d['A_ratio']:.3f} | {d['dev_ratio']:.2f} ± {d['dev_ratio_se']:.2f} | "
                  f"{d['angle_deg']:.1f} ± {d['angle_deg_se']:.1f} | {d['decay_exponent']:.2f} ± "
                  f"{d['decay_exponent_se']:.2f} | {d['sfrac']:.3f} ± {d['sfrac_se']:.3f} |")
    cols = ["geometry", "lam", *COLUMNS]
    with open(os.path.join(a.out, "active_linear.csv"), "w") as f:
        f.write(",".join(cols) + "\n")
        for d in rows:
            f.write(",".join(str(d[c]) if isinstance(d[c], str) else f"{d[c]:.8g}" for c in cols) + "\n")
    discs = [stores["disc", lam] for lam in LAMS]
    amplification_by_kind(discs, os.path.join(a.out, "active_A_by_kind.png"))
    amplification_histograms(discs, os.path.join(a.out, "active_A_histograms.png"))
    # A against chord length (discs, loads within 0.25 R of the centre)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    centres = np.sqrt(EDGES[1:] * EDGES[:-1])
    lines = ["lam,length," + ",".join(f"A_{k}" for k in ("mean", "se", "networks"))]
    print("\n| lambda/L | " + " | ".join(f"{c:.3f} L" for c in centres) + " |")
    print("|---|" + "---|" * len(centres))
    for j, s in enumerate(discs):
        per = chords(s.params, a.chords)
        cols = [c[np.isfinite(c)] for c in per.T]          # networks with chords in the bin
        cnt = np.array([len(c) for c in cols])
        mean = np.array([c.mean() if len(c) else np.nan for c in cols])
        se = np.array([c.std(ddof=1) / np.sqrt(len(c)) if len(c) > 1 else np.nan for c in cols])
        lam = derived_constants(dict(s.params, R=s.params["R"]))["lam"]
        ok = cnt >= min(10, a.chords)                  # bins with chords in enough networks
        ax.errorbar(centres[ok] / lam, mean[ok], se[ok], fmt="o-", ms=3, capsize=2, color=f"C{j}",
                    label=f"lambda/L = {lam:.3g} ({a.chords} discs)")
        for c, m, e, k in zip(centres, mean, se, cnt):
            lines.append(f"{lam:.4g},{c:.5g},{m:.6g},{e:.3g},{k}")
        print(f"| {lam:.3g} | " + " | ".join(f"{m:.3f} ± {e:.3f}" if k >= min(10, a.chords) else "-"
                                               for m, e, k in zip(mean, se, cnt)) + " |")
        summary[f"chords_{lam:.3g}"] = dict(length=centres.tolist(), A=mean.tolist(), se=se.tolist())
    ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
    ax.set_xscale("log")
    ax.set_xlabel("chord length / lambda")
    ax.set_ylabel("A of a pair on the chord = its strain under e = 1")
    ax.set_title("transmission against pair length (chords along one filament)", fontsize=10)
    ax.legend(fontsize=8)
    save_figure(fig, os.path.join(a.out, "active_chord_transmission.png"))
    with open(os.path.join(a.out, "active_chords.csv"), "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(os.path.join(a.out, "active_linear_summary.json"), "w") as f:
        json.dump(summary, f, indent=1)


if __name__ == "__main__":
    main()
