"""Issue 31's speed targets, each against its anchor, back to back in one run.

Per checkout (``--code NAME=PATH``, e.g. the main of two turns ago, the code
before the change and this one) a worker process (``PYTHONPATH`` = the
checkout, single-threaded BLAS) runs, network by network, the checkouts
interleaved in a rotating order so that all see the same load:

* ``greens``: the whole ``femnet greens`` job of one network
  (:func:`femnet.greens.runner.greens_result`: generation, one factorization,
  32 sources x 3 columns, certified solves, energy checks, binning) at
  L/l_c 29.1, box 4 L, and the whole ``femnet ensemble`` job of a disc
  R = 2 L (:func:`femnet.ensemble.runner.network_result`) right before it:
  ``per_source_gain = disc / (greens / sources)``;
* ``ensemble``: the R = L disc job (:func:`~femnet.ensemble.runner.network_result`)
  against a bare CHOLMOD (cvxopt, AMD) factor + 3-column solve of the same
  pre-scaled stiffness (this script's :func:`bare`, the same code in every
  worker);
* ``solve5``: ``femnet solve`` of an R = 5 L network (the CLI's ``main``:
  read, solve, write) against the same bare solve.

Every ratio is of two times measured in the same worker, one right after the
other, as wall time and as the process's CPU time (on a shared machine the
CPU time of a single-threaded worker is far less disturbed by the other
jobs); medians and the spread (min-max over the networks or repeats) are
printed per checkout.

    python benchmarks/engine_speed.py --code old=/tmp/old --code new=. -n 6 --repeats 5
"""

import argparse
import json

import numpy as np

from ensemble_speed import ask, start

WORKER = r'''
import contextlib, io, json, os, sys, tempfile, time
import numpy as np
from femnet.ensemble.grid import Grid
from femnet.ensemble.runner import make_params, make_network, network_result
from femnet.frame.assembly import element_system
from femnet.frame.dofs import make_dofs
from femnet.greens.runner import greens_result, make_greens_params
try:
    from femnet.frame.loads import make_load
except ImportError:
    from femnet.frame.response import make_load

REF = dict(L_over_lc=29.1, lam=0.191)
LOADS = [("monopole", {"angle": 0}), ("monopole", {"angle": 90}), ("dipole", {})]
SOURCES = int(sys.argv[1])
dp1, g1 = make_params(REF["L_over_lc"], 1.0, 0, lam=REF["lam"]), Grid(R=1.0)
dp2, g2 = make_params(REF["L_over_lc"], 2.0, 0, lam=REF["lam"]), Grid(R=2.0)
gp = make_greens_params(REF["L_over_lc"], 4.0, SOURCES, 0, lam=REF["lam"])
gg = Grid(R=2.0, nr=gp["nr"])
tmp = tempfile.mkdtemp()


def bare(net):
    """Seconds of a plain CHOLMOD (cvxopt, AMD) factor + solve of the 3 loads of ``net``."""
    from cvxopt import cholmod, matrix, spmatrix
    dofs = make_dofs(net)
    K = element_system(net, dofs)
    B = np.column_stack([make_load(net, dofs, s, K).rhs for s in LOADS])
    d = 1 / np.sqrt(K.diagonal())
    r, c, v = K.triplets(lower=True)
    v = v * d[r] * d[c]
    Iv, Jv, Vv = matrix(r.astype(np.int64)), matrix(c.astype(np.int64)), matrix(v)
    b = matrix(np.asfortranarray(B * d[:, None]))
    c0, t0 = time.process_time(), time.perf_counter()
    A = spmatrix(Vv, Iv, Jv, K.shape)
    F = cholmod.symbolic(A)
    cholmod.numeric(A, F)
    cholmod.solve(F, b)
    return (time.perf_counter() - t0, time.process_time() - c0), int(dofs.n_dof)


def greens(i):
    c0, t0 = time.process_time(), time.perf_counter()
    network_result(dp2, i, g2)
    c1, t1 = time.process_time(), time.perf_counter()
    greens_result(gp, i, gg)
    c2, t2 = time.process_time(), time.perf_counter()
    return dict(disc=t1 - t0, greens=t2 - t1, gain=(t1 - t0) / ((t2 - t1) / SOURCES),
                cpu_disc=c1 - c0, cpu_greens=c2 - c1, cpu_gain=(c1 - c0) / ((c2 - c1) / SOURCES))


def ensemble(i):
    c0, t0 = time.process_time(), time.perf_counter()
    network_result(dp1, i, g1)
    c, t = time.process_time() - c0, time.perf_counter() - t0
    (b, cb), n = bare(make_network(dp1, i))
    return dict(total=t, bare=b, ratio=t / b, cpu_total=c, cpu_bare=cb, cpu_ratio=c / cb, n_dof=n)


def solve5(seed):
    from femnet.cli import main
    from femnet.io.npz import load_network, save_network
    from femnet.network import make_disc_network
    path, out = os.path.join(tmp, "net5.npz"), os.path.join(tmp, "sol5.npz")
    with contextlib.redirect_stdout(io.StringIO()):    # the command's report
        if not os.path.exists(path):
            save_network(path, make_disc_network(R=5.0, seed=seed, **REF))
            main(["solve", path, "-o", out])           # start-up
        c0, t0 = time.process_time(), time.perf_counter()
        main(["solve", path, "-o", out])
        c, t = time.process_time() - c0, time.perf_counter() - t0
    (b, cb), n = bare(load_network(path))
    return dict(total=t, bare=b, ratio=t / b, cpu_total=c, cpu_bare=cb, cpu_ratio=c / cb, n_dof=n)


for i in range(2):                                     # start-up: imports, first calls
    network_result(dp1, 1000 + i, g1)
greens_result(gp, 1000, gg)
import femnet
print(json.dumps({"femnet": os.path.dirname(femnet.__file__)}), flush=True)
for line in sys.stdin:
    kind, i = line.split()
    print(json.dumps({"greens": greens, "ensemble": ensemble, "solve5": solve5}[kind](int(i))), flush=True)
'''


def spread(values, fmt="{:.2f}"):
    v = np.asarray(values, float)
    return f"{fmt.format(np.median(v))} ({fmt.format(v.min())}-{fmt.format(v.max())})"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--code", action="append", required=True, metavar="NAME=PATH",
                    help="a checkout to measure (repeat: the first is the reference of new/old)")
    ap.add_argument("-n", type=int, default=6, help="networks of the greens and ensemble cases")
    ap.add_argument("--repeats", type=int, default=5, help="R = 5 L solves (0: skip)")
    ap.add_argument("--sources", type=int, default=32, help="sources per greens network")
    ap.add_argument("--cases", default="greens,ensemble,solve5", help="comma-separated cases to run")
    args = ap.parse_args()
    paths = dict(c.split("=", 1) for c in args.code)
    names = list(paths)
    workers = {k: start(v, WORKER, args.sources) for k, v in paths.items()}
    cases = args.cases.split(",")
    res = {case: {k: [] for k in names} for case in cases}
    for case in cases:
        count = args.repeats if case == "solve5" else args.n
        for i in range(count):
            order = names[i % len(names):] + names[:i % len(names)]      # rotating order
            for k in order:
                res[case][k].append(ask(workers[k], case, 0 if case == "solve5" else i))
    for w in workers.values():
        w.stdin.close()
        w.wait()
    out = {}
    for case in cases:
        print(f"\n{case}: median (min-max)")
        for k in names:
            rows = res[case][k]
            for cpu in ("", "cpu_"):
                if case == "greens":
                    line = (f"greens {spread([r[cpu + 'greens'] for r in rows], '{:.3f}')} s, disc R = 2 L "
                            f"{spread([r[cpu + 'disc'] for r in rows], '{:.3f}')} s, per-source gain "
                            f"{spread([r[cpu + 'gain'] for r in rows])}")
                else:
                    line = (f"{spread([r[cpu + 'total'] for r in rows], '{:.4f}')} s, bare "
                            f"{spread([r[cpu + 'bare'] for r in rows], '{:.4f}')} s, ratio "
                            f"{spread([r[cpu + 'ratio'] for r in rows])} (dofs {rows[0]['n_dof']})")
                print(f"  {k:8s} {'CPU ' if cpu else 'wall'} {line}")
        first = res[case][names[0]]
        for k in names[1:]:
            for cpu in ("", "cpu_"):
                key = cpu + ("greens" if case == "greens" else "total")
                rel = [b[key] / a[key] for a, b in zip(first, res[case][k])]
                print(f"  {k} / {names[0]} {'CPU' if cpu else 'wall'} time, per network: {spread(rel)}")
        out[case] = res[case]
    print("\n" + json.dumps(out))


if __name__ == "__main__":
    main()
