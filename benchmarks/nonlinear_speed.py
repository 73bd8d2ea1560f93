"""``auto`` against the one-element curves at the nine points of docs/nonlinear.md's study,
back to back, each curve in its own process (docs/performance.md, "Nonlinear answers you
can trust: what they cost").

    python benchmarks/nonlinear_speed.py [--old REV] [--rounds N] [--skip-last] -o speed.jsonl

Per point, in this order: the one-element curve of the string element the issue's speed
target was set against (``--old``, default ea3c0b0, checked out by ``git archive`` into a
temporary folder), the one-element curve of this tree, and this tree's ``auto``; seed 1,
12 geometric steps from 1e-3 to 0.3, single-threaded, CPU seconds of ``shear_run`` alone.
Prints a table and the medians of ``auto`` over each baseline; ``--skip-last`` leaves out
L/l_c = 29.1, lambda/L = 0.412 (about 10 minutes for ``auto``).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
POINTS = ((15, 0.089, 2.5), (15, 0.191, 2.5), (20, 0.089, 2.2), (20, 0.191, 2.2), (15, 0.412, 2.5),
          (29.1, 0.089, 2.2), (20, 0.412, 2.2), (29.1, 0.191, 2.2), (29.1, 0.412, 2.2))

CURVE = """
import sys, time, json
sys.path.insert(0, {tree!r})
import numpy as np
from femnet.nonlinear.shear import shear_run, strain_steps
strains = strain_steps(0.3, 12, "log", 1e-3)
kw = {kw}
t = time.process_time()
r = shear_run({L}, ({box}, {box}), 1, strains, lam={lam}, **kw)
print(json.dumps(dict(cpu=time.process_time() - t, n_dof=r.n_dof, status=r.status)))
"""


def curve(tree, L, lam, box, kw):
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH="")
    code = CURVE.format(tree=tree, kw=kw, L=L, lam=lam, box=box)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         cwd=tempfile.gettempdir())
    if out.returncode:
        raise SystemExit(f"curve failed ({tree}, {L}, {lam}, {kw}): {out.stderr[-400:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", default="ea3c0b0")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--skip-last", action="store_true")
    ap.add_argument("-o", "--output", default="speed.jsonl")
    args = ap.parse_args()
    old = tempfile.mkdtemp(prefix="femnet-old-")
    arch = subprocess.run(["git", "archive", args.old, "femnet"], cwd=ROOT, capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", old], input=arch.stdout, check=True)
    points = POINTS[:-1] if args.skip_last else POINTS
    rows = []
    with open(args.output, "a") as fh:
        for rnd in range(args.rounds):
            for L, lam, box in points:
                got = {"old": curve(old, L, lam, box, "{}"), "1": curve(ROOT, L, lam, box, "{'segment_elements': 1}"),
                       "auto": curve(ROOT, L, lam, box, "{}")}
                row = dict(round=rnd, L=L, lam=lam, box=box, **{f"{k}_{q}": v[q] for k, v in got.items()
                                                                  for q in ("cpu", "n_dof", "status")})
                fh.write(json.dumps(row) + "\n")
                fh.flush()
                rows.append(row)
                print(f"{L} {lam} {box}: old {row['old_cpu']:.2f} s, 1 {row['1_cpu']:.2f} s ({row['1_status']}), "
                      f"auto {row['auto_cpu']:.2f} s ({row['auto_n_dof']} dofs): auto / old "
                      f"{row['auto_cpu'] / row['old_cpu']:.2f}, auto / 1 {row['auto_cpu'] / row['1_cpu']:.2f}",
                      flush=True)
    for base in ("old", "1"):
        print(f"median auto / {base}: {statistics.median(r['auto_cpu'] / r[base + '_cpu'] for r in rows):.2f}")


if __name__ == "__main__":
    main()
