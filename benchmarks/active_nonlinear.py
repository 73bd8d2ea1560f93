"""One nonlinear A(F) curve of femnet active (issue 33; docs/active.md, "The nonlinear regime";
docs/performance.md): its cost, its convergence against fixed element counts and the error
estimate's tolerance, and the minimisation against the stability-tracked path.

    python benchmarks/active_nonlinear.py --network 4 --cases minimise:auto:1e-3 minimise:auto:2.5e-4 \\
        minimise:4 minimise:8 track:auto:1e-3 -o curve.json

A case is ``PATH:ELEMENTS[:TOL]``: ``PATH`` minimise or track, ``ELEMENTS`` auto (refined to the
error estimate's tolerance ``TOL``) or a fixed count per segment.  The curve: the bond pair of
network ``--network`` of seed 1 (the networks of ``femnet active --seed 1``), contractile unless
``--extensile``, at the 21 levels 1e-2 .. 1e3 kappa / l_c^2 of the study, R = L, L/l_c 29.1.
Prints per case the wall and CPU time and A at each level; writes them as JSON.
"""

import argparse
import json
import os
import sys
import time

import numpy as np


def curve(lam, network, sign, path, elements, tol):
    from femnet.active.study import buckling_scale, make_active_params, make_network, place, signed
    from femnet.analysis import active as am
    from femnet.nonlinear.newton import NewtonOptions
    from femnet.nonlinear.problem import solve_problem_path
    from femnet.problem.convert import network_to_problem
    levels = np.logspace(-2, 3, 21)
    p = make_active_params(29.1, 1, R=1.0, lam=lam, kinds=["bond"], levels=levels)
    prob = network_to_problem(make_network(p, network))
    q, c = place(p, prob, network, "bond")
    A, err, elems = [], [], []

    def record(k, s):
        A.append(am.active_measures(s.solution, c, p["window"], s.end_forces)["A"])
        err.append(s.error)
        elems.append(int(s.sub.counts.sum()))
    t, cpu = time.perf_counter(), time.process_time()
    status = "ok"
    try:
        solve_problem_path(signed(q, sign * levels[-1] * buckling_scale(p)), levels / levels[-1], record,
                           options=NewtonOptions(on_indefinite="shift" if path == "minimise" else "track"),
                           segment_elements=elements, error_tol=tol)
    except Exception as exc:                     # the path ends: the levels reached are kept
        status = f"{type(exc).__name__}: {exc}"
    return dict(levels=levels.tolist(), A=A, error=err, elements=elems, status=status,
                wall=time.perf_counter() - t, cpu=time.process_time() - cpu, segments=prob.n_segments)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lambda-over-L", dest="lam", type=float, default=0.191)
    ap.add_argument("--network", type=int, default=4)
    ap.add_argument("--extensile", action="store_true")
    ap.add_argument("--cases", nargs="+", default=["minimise:auto:1e-3"])
    ap.add_argument("-o", "--output", default=None)
    a = ap.parse_args()
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = {}
    for case in a.cases:
        path, elements, *tol = case.split(":")
        r = curve(a.lam, a.network, -1.0 if a.extensile else 1.0, path,
                  elements if elements == "auto" else int(elements), float(tol[0]) if tol else 1e-3)
        out[case] = r
        print(f"{case}: {r['status'][:100]}; {len(r['A'])} levels, wall {r['wall']:.1f} s, CPU {r['cpu']:.1f} s, "
              f"{r['elements'][-1] if r['elements'] else 0} elements at the last; A: "
              + " ".join(f"{v:.4g}" for v in r["A"]), flush=True)
    if a.output:
        with open(a.output, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
