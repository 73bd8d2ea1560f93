"""Cells pulling on networks beyond the linear regime (issue 33; docs/active.md, "The nonlinear
regime"): A(F) of contractile and extensile bond pairs at lambda/L 0.089, 0.191, 0.412 on the
R = L discs at L/l_c 29.1, from the linear regime to far beyond the buckling scale kappa / l_c^2.

    python examples/15_active_nonlinear.py -n 16            # run what is missing, then table and figures
    python examples/15_active_nonlinear.py --no-run         # from existing runs
    python examples/15_active_nonlinear.py -n 2 --L-over-lc 15 --R 0.6 --runs /tmp/r --out /tmp/f   # tiny

Each run is one resumable command line (rerunning continues or extends it to a larger -n):

    femnet active --L-over-lc 29.1 --lambda-over-L LAM --R 1 -n N --seed 1 --kinds bond \\
        --forces F_1 ... F_k --path PATH --workers 2 -q -o runs/active_nl_lamLAM.h5   (PATH minimise)
    ... --path track -o runs/active_nl_track_lamLAM.h5                                    (with --track)

with the levels geometric, four per decade, from 1e-2 to 1e3 kappa / l_c^2 (to 10^1.5 = 31.6 at
lambda/L 0.089, where the buckling scale is 1/300 of the stretching modulus: 31.6 kappa / l_c^2
is 0.1 mu, and paths to 1e2 (0.33 mu) ran minutes per network and mostly ended before it).  Writes to
``--out``: ``active_nonlinear.csv`` (the ensemble tables; run ``LAM`` minimised, ``LAM track``
tracked), ``active_nonlinear_summary.json`` (per run and sign: the linear A, the onset of amplification, the largest A and A_ref,
the sign change of an extensile pair's A) and the figures ``active_A_of_F.png``,
``active_buckled_shells.png``; markdown tables on stdout.
"""

import argparse
import csv
import json
import os
import subprocess
import sys

import numpy as np

LAMS = (0.089, 0.191, 0.412)
HERE = os.path.dirname(os.path.abspath(__file__))
#: the columns of the CSV and the markdown table
SHOW = ("n", "A", "A_se", "A_median", "A_ref", "A_ref_se", "dev_ratio", "angle_deg", "sfrac",
        "n_buckled", "n_buckled_se", "n_over_euler", "max_bow", "error_max")


def levels(lam):
    """Four a decade from 1e-2 kappa / l_c^2: to 1e3, or 10^1.5 at lambda/L 0.089."""
    top = 1.5 if lam < 0.1 else 3.0
    return np.logspace(-2, top, int(round(4 * (top + 2))) + 1)


def path(a, lam, track=False):
    return os.path.join(a.runs, f"active_nl_{'track_' if track else ''}lam{lam:g}.h5")


def run(lam, a, n, track=False):
    env = dict(os.environ, PYTHONPATH=os.path.dirname(HERE) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    subprocess.run([sys.executable, "-m", "femnet", "active", "--L-over-lc", str(a.L_over_lc), "--lambda-over-L",
                    str(lam), "--R", str(a.R), "-n", str(n), "--seed", "1", "--kinds", "bond", "--forces",
                    *[f"{v:.4g}" for v in levels(lam)], "--path", "track" if track else "minimise", "--workers",
                    str(a.workers), "-q", "-o", path(a, lam, track)],
                   check=True, env=env, stdout=subprocess.DEVNULL)


def summary(store, table):
    """Per sign: the linear A, the lowest level where the mean A is twice it (onset), the
    largest mean A and A_ref, and the lowest level where an extensile pair's mean A is
    negative (rectification)."""
    from femnet.active.store import COLUMNS
    out = {}
    c = {k: COLUMNS.index(k) for k in COLUMNS}
    for s, sign in enumerate(store.params["signs"]):
        t = table[(table[:, c["sign"]] == s) & (table[:, c["n"]] > 0)]
        lin = float(t[0, c["A"]])
        F, A = t[:, c["level"]], t[:, c["A"]]
        up = np.flatnonzero(np.abs(A) >= 2 * abs(lin))
        neg = np.flatnonzero(A < 0) if lin > 0 else np.zeros(0, int)
        out[sign] = dict(A_linear=lin, onset=float(F[up[0]]) if len(up) else None,
                         A_max=float(np.nanmax(A)), A_min=float(np.nanmin(A)),
                         A_ref_max=float(np.nanmax(t[:, c["A_ref"]])),
                         sign_change=float(F[neg[0]]) if len(neg) else None,
                         n_top=int(t[-1, c["n"]]), level_top=float(F[-1]))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-n", type=int, default=20, help="networks per lambda/L, minimised paths (default 20)")
    ap.add_argument("--track", type=int, default=0, metavar="N",
                    help="also N networks with tracked paths at lambda/L 0.191 (default 0)")
    ap.add_argument("--L-over-lc", dest="L_over_lc", type=float, default=29.1)
    ap.add_argument("--R", type=float, default=1.0)
    ap.add_argument("--runs", default=os.path.join(os.path.dirname(HERE), "runs"))
    ap.add_argument("--out", default=os.path.join(os.path.dirname(HERE), "docs", "figures"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-run", action="store_true", help="use the existing runs only")
    a = ap.parse_args()
    sys.path.insert(0, os.path.dirname(HERE))
    from femnet.active.store import COLUMNS, ActiveStore
    from femnet.plot.active import amplification_curves, buckled_shells
    os.makedirs(a.runs, exist_ok=True)
    os.makedirs(a.out, exist_ok=True)
    stores, rows, summ = [], [], {}
    runs = [(lam, False) for lam in LAMS] + ([(0.191, True)] if a.track else [])
    for lam, track in runs:
        if not a.no_run:
            run(lam, a, a.track if track else a.n, track)
        s = ActiveStore.load(path(a, lam, track))
        stores.append(s)
        t = s.summary()
        key = f"{lam:g}" + (" track" if track else "")
        summ[key] = summary(s, t)
        for r in t:
            rows.append([key, s.params["signs"][int(r[1])], f"{r[2]:g}"] +
                        [f"{r[COLUMNS.index(k)]:.6g}" for k in SHOW])
    with open(os.path.join(a.out, "active_nonlinear.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["run", "sign", "level"] + list(SHOW))
        w.writerows(rows)
    with open(os.path.join(a.out, "active_nonlinear_summary.json"), "w") as f:
        json.dump(summ, f, indent=1)
    amplification_curves(stores, os.path.join(a.out, "active_A_of_F.png"))
    buckled_shells(stores, os.path.join(a.out, "active_buckled_shells.png"))
    print("| run | sign | F l_c^2/kappa | " + " | ".join(SHOW) + " |")
    print("|" + "---|" * (3 + len(SHOW)))
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print(json.dumps(summ, indent=1))


if __name__ == "__main__":
    main()
