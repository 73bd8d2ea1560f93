"""Ensemble-level error budget (docs/performance.md):

1. statistical error of the modes against ensemble size N (one file extended
   100 -> 300 -> 1000 -> 3000 networks: the jackknife SE and the N it costs);
2. the short-segment contraction threshold against the error *in the modes*
   (paired: the same 500 networks at each threshold, difference in units of SE).

    python benchmarks/ensemble_error.py [--out DIR] [--workers 2]
"""

import argparse
import os
import time

import numpy as np

from femnet.ensemble.analysis import Ensemble
from femnet.ensemble.runner import make_params, run_ensemble

MODES = ("g_r_0", "g_f_0", "g_f_2", "g_n_0", "h_r_0")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="/tmp/femnet-ensemble-error")
    ap.add_argument("--workers", type=int, default=None)
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)

    print("## Statistical error against ensemble size (R = L, L/l_c = 29.1, lambda/L = 0.191)\n")
    print("| N | wall s | " + " | ".join(f"SE {m} (r = 0.475)" for m in MODES) + " |")
    print("|---|---|" + "---|" * len(MODES))
    path = os.path.join(a.out, "size.h5")
    params = make_params(29.1, 1.0, seed=1, lam=0.191)
    rows = []
    for n in (100, 300, 1000, 3000):
        t0 = time.perf_counter()
        run_ensemble(path, n, params, workers=a.workers, progress=False)
        e = Ensemble.load(path)
        m = e.modes()
        i = np.argmin(np.abs(e.r - 0.475))
        se = [m[k][1][i] for k in MODES]
        rows.append(se)
        print(f"| {n} | {time.perf_counter() - t0:.1f} | " + " | ".join(f"{s:.2e}" for s in se) + " |")
    rows = np.array(rows)
    slope = np.polyfit(np.log([100, 300, 1000, 3000]), np.log(rows), 1)[0]
    print("\nlog-log slope of SE against N per mode: " +
          ", ".join(f"{k} {s:.2f}" for k, s in zip(MODES, slope)) + " (1/sqrt(N): -0.5)\n")

    print("## Contraction threshold against the error in the modes (500 paired networks)\n")
    print("| min_segment / l_c | max over bins and modes of |mode - mode(0)| / SE | failures |")
    print("|---|---|---|")
    ref = None
    for ms in (0.0, 1e-4, 1e-3, 1e-2, 3e-2):
        pth = os.path.join(a.out, f"ms{ms:g}.h5")
        run_ensemble(pth, 500, make_params(29.1, 1.0, seed=7, lam=0.191, min_segment=ms),
                     workers=a.workers, progress=False)
        e = Ensemble.load(pth)
        m = e.modes()
        if ref is None:
            ref = m
        dev = max(np.nanmax(np.abs(m[k][0] - ref[k][0]) / ref[k][1]) for k in MODES)
        print(f"| {ms:g} | {dev:.3g} | {sum(e.failures.values())} |")


if __name__ == "__main__":
    main()
