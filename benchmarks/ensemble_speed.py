"""Issue 20's speed targets, old code against new, side by side in one run.

The two ratios of ``femnet bench targets`` without its CLI runs (so that
this script measures the library, not the runner or the store):

* R = L ensemble, per network: ``make_network`` + ``solve`` of the three
  loads + ``bin_response`` (what :func:`femnet.ensemble.runner.network_result`
  does), against a bare CHOLMOD (AMD) factor + 3-column solve of the same
  pre-scaled stiffness (:func:`femnet.bench.cases._bare_cvxopt`), in the same
  process, right after;
* R = 5 L ``femnet solve`` of the reference network (``femnet.cli.main``,
  the whole command: read, solve, write) against the same bare solve.

Each code path runs in its own worker process (``PYTHONPATH`` = a checkout),
fed network by network and interleaved (A B, B A, ...), so that both see the
same load on a shared machine; medians over the networks.

    python benchmarks/ensemble_speed.py --old /path/to/main/checkout --new . -n 25
"""

import argparse
import json
import os
import subprocess
import sys

import numpy as np

WORKER = r'''
import contextlib, io, json, os, sys, tempfile, time
import numpy as np
from femnet.ensemble.runner import make_params, make_network, LOADS
from femnet.ensemble.grid import Grid, bin_response
from femnet.frame.response import solve, compile_model, make_load
from femnet.bench.cases import _bare_cvxopt
from femnet.timing import record

p = make_params(29.1, 1.0, 0, lam=0.191)
grid = Grid(R=1.0)
tmp = tempfile.mkdtemp()


def ensemble(i):
    t0 = time.perf_counter()
    net = make_network(p, i)
    t1 = time.perf_counter()
    with record() as st:
        sols = solve(net, list(LOADS))
    t2 = time.perf_counter()
    bin_response(net, sols, grid)
    t3 = time.perf_counter()
    fm = compile_model(net)
    B = np.column_stack([make_load(net, fm.dofs, s, fm.system).rhs for s in LOADS])
    bare = _bare_cvxopt(fm.system, B)
    return dict(gen=t1 - t0, solve=t2 - t1, bin=t3 - t2, total=t3 - t0, bare=bare,
                n_dof=int(fm.dofs.n_dof), ordering=sols[0].info.ordering,
                **{"stage_" + k: v for k, v in st.items()})


def solve5(seed):
    from femnet.bench.cases import REF
    from femnet.cli import main
    from femnet.io.npz import load_network, save_network
    from femnet.network import make_disc_network
    path, out = os.path.join(tmp, "net5.npz"), os.path.join(tmp, "sol5.npz")
    with contextlib.redirect_stdout(io.StringIO()):    # the command's report
        if not os.path.exists(path):
            save_network(path, make_disc_network(R=5.0, seed=seed, **REF))
            main(["solve", path, "-o", out])           # start-up
        t0 = time.perf_counter()
        main(["solve", path, "-o", out])
        t = time.perf_counter() - t0
    net = load_network(path)
    fm = compile_model(net)
    B = np.column_stack([make_load(net, fm.dofs, s, fm.system).rhs for s in LOADS])
    return dict(total=t, bare=_bare_cvxopt(fm.system, B), n_dof=int(fm.dofs.n_dof))


for i in range(3):                                     # start-up: imports, first calls
    ensemble(1000 + i)
import femnet
print(json.dumps({"femnet": os.path.dirname(femnet.__file__)}), flush=True)
for line in sys.stdin:
    kind, i = line.split()
    print(json.dumps(ensemble(int(i)) if kind == "ens" else solve5(int(i))), flush=True)
'''


def start(path, worker=WORKER, *args):
    """A single-threaded worker process running ``worker`` (with ``args``) on the
    checkout ``path``; it answers :func:`ask`."""
    env = dict(os.environ, PYTHONPATH=os.path.abspath(path), OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1")
    w = subprocess.Popen([sys.executable, "-P", "-c", worker, *map(str, args)], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, text=True, env=env)
    where = json.loads(w.stdout.readline())["femnet"]
    assert os.path.realpath(where).startswith(os.path.realpath(path)), (where, path)
    return w


def ask(w, kind, i):
    w.stdin.write(f"{kind} {i}\n")
    w.stdin.flush()
    return json.loads(w.stdout.readline())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", required=True, help="checkout of the old code")
    ap.add_argument("--new", default=".", help="checkout of the new code")
    ap.add_argument("-n", type=int, default=25, help="R = L networks")
    ap.add_argument("--solve-repeats", type=int, default=5, help="R = 5 L solves (0: skip)")
    args = ap.parse_args()
    paths = {"old": args.old, "new": args.new}
    workers = {k: start(v) for k, v in paths.items()}
    res = {k: [] for k in paths}
    for i in range(args.n):
        for k in (("old", "new") if i % 2 == 0 else ("new", "old")):
            res[k].append(ask(workers[k], "ens", i))
    res5 = {k: [] for k in paths}
    for j in range(args.solve_repeats):
        for k in (("old", "new") if j % 2 == 0 else ("new", "old")):
            res5[k].append(ask(workers[k], "solve5", 0))
    for w in workers.values():
        w.stdin.close()
        w.wait()

    def med(rows, key):
        return float(np.median([r.get(key, 0.0) for r in rows]))

    print(f"R = L ensemble: {args.n} networks, medians (ms); dofs median "
          f"{int(np.median([r['n_dof'] for r in res['new']]))}; orderings "
          + ", ".join(f"{k} {sorted({r['ordering'] for r in res[k]})}" for k in paths))
    keys = ["gen", "solve", "bin", "total", "bare"]
    stages = sorted({s for k in paths for r in res[k] for s in r if s.startswith("stage_")})
    print(f"{'':24s} {'old':>9s} {'new':>9s}")
    for key in keys + stages:
        print(f"{key:24s} " + " ".join(f"{med(res[k], key) * 1e3:9.2f}" for k in paths))
    # the bare solve is the same code in both workers: pooled, its median is steadier
    pooled = float(np.median([r["bare"] for k in paths for r in res[k]]))
    for k in paths:
        ratio = med(res[k], "total") / med(res[k], "bare")
        paired = np.median([r["total"] / r["bare"] for r in res[k]])
        print(f"ratio {k}: {ratio:.2f} (median of per-network ratios {paired:.2f}; "
              f"against the pooled bare median {pooled * 1e3:.2f} ms: "
              f"{med(res[k], 'total') / pooled:.2f})")
    print("new / old total, median of per-network ratios: "
          f"{np.median([n['total'] / o['total'] for o, n in zip(res['old'], res['new'])]):.3f}")
    if args.solve_repeats:
        print(f"R = 5 L femnet solve: {args.solve_repeats} repeats, dofs {res5['new'][0]['n_dof']}, "
              "medians (s)")
        for k in paths:
            t, b = med(res5[k], "total"), med(res5[k], "bare")
            paired = np.median([r["total"] / r["bare"] for r in res5[k]])
            print(f"{k}: solve {t:.3f} bare {b:.3f} ratio {t / b:.2f} (median of per-repeat "
                  f"ratios {paired:.2f})")
        print("new / old solve, per repeat: " + ", ".join(
            f"{n['total'] / o['total']:.2f}" for o, n in zip(res5["old"], res5["new"])))


if __name__ == "__main__":
    main()
