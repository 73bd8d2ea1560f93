"""The error estimate of the nonlinear solve against the true error, and the defaults on the
benchmarks (docs/nonlinear.md, "The error estimate" and "Benchmarks").

    python benchmarks/nonlinear_estimate.py calibrate     # estimate / error per element count
    python benchmarks/nonlinear_estimate.py defaults      # every benchmark with the defaults

``calibrate``: each case solved with a fixed number of elements per segment; the estimate
at the last point (:func:`femnet.nonlinear.estimate.estimate`, its largest relative part)
against the relative error of the case's answer (the cantilever's tip, the column's end
shortening, the imperfect fibre's shortening) against its reference (tests/independent_elastica.py,
the closed-form elastica; the fibre's against 32 elements per segment).
``defaults``: the same cases and Lee's frame with ``segment_elements="auto"``: answer,
error, elements, CPU time.
"""

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

from femnet.io.problemfile import problem_from_dict  # noqa: E402
from femnet.nonlinear.problem import solve_problem_nonlinear  # noqa: E402

from independent_elastica import LEE_LIMIT  # noqa: E402
from test_nonlinear import elastica_tip  # noqa: E402
from test_nonlinear_benchmarks import (PE, cantilever, column, elastica_shortening,  # noqa: E402
                                       lee_doc, solve)


def kink(P_ratio=1.05):
    P = P_ratio * PE * 1e-3
    return {"femnet_problem": 1, "nodes": [[0, 0], [0.5, 1e-5], [1, 0]], "fibres": [{"nodes": [0, 1, 2]}],
            "material": {"mu": 1e3, "kappa": 1e-3},
            "supports": [{"node": 0, "fix": ["x", "y"]}, {"node": 2, "fix": ["y"]}],
            "loads": [{"node": 2, "force": [-P, 0.0]}]}


def cases():
    """``(name, problem dict, answer(solution) -> float vector, reference)``."""
    out = []
    for P in (1, 3, 10):
        ux, uy, th = elastica_tip(P)
        out.append((f"cantilever PL^2/EI = {P}", cantilever(P),
                    lambda s: np.array([*s.displacement[1], s.rotation[0, 1]]), np.array([ux, -uy, -th])))
    for r in (1.05, 1.5, 2.0):
        out.append((f"column {r} P_E, 1 segment", column(r), lambda s: -s.displacement[-1, :1],
                    np.array([elastica_shortening(r)])))
    return out


def note(sol):
    return next(n for n in sol.notes if "geometrically nonlinear" in n)


def calibrate():
    print("| case | elements per segment | estimate | error | estimate / error |")
    print("|---|---|---|---|---|")
    rows = cases()
    ref_kink = -solve(kink(), segment_elements=32, steps=40)[0].displacement[2, 0]
    rows.append(("imperfect fibre 1.05 P_E (2 segments)", kink(), lambda s: -s.displacement[2, :1],
                 np.array([ref_kink])))
    for name, doc, answer, ref in rows:
        for K in (1, 2, 4, 8, 16):
            try:
                sol, path = solve(doc, segment_elements=K, steps=20)
            except Exception as exc:                                   # noqa: BLE001
                print(f"| {name} | {K} | failed: {str(exc)[:60]} | | |")
                continue
            err = float(np.max(np.abs(answer(sol) - ref) / np.abs(ref)))
            est = float(path["path_error"][-1])
            print(f"| {name} | {K} | {est:.2e} | {err:.2e} | {est / err:.2f} |")


def defaults():
    print("| case | answer | reference | relative error | elements | CPU s |")
    print("|---|---|---|---|---|---|")
    rows = cases() + [(f"column {r} P_E, 4 segments", column(r, 4), lambda s: -s.displacement[-1, :1],
                       np.array([elastica_shortening(r)])) for r in (1.05, 1.5, 2.0)]
    for name, doc, answer, ref in rows:
        for arc in (False, True):
            t = time.process_time()
            sol, path = solve(doc, arc_length=arc)
            cpu = time.process_time() - t
            got = answer(sol)
            err = float(np.max(np.abs(got - ref) / np.abs(ref)))
            print(f"| {name}{', arc length' if arc else ''} | {np.array2string(got, precision=6)} | "
                  f"{np.array2string(ref, precision=6)} | {err:.1e} | {path['segment_elements'].tolist()} | {cpu:.2f} |")
    t = time.process_time()
    sol, path = solve(lee_doc(2.0), arc_length=True)
    cpu = time.process_time() - t
    lam = float(note(sol).split("limit point at load factor ")[1].split(":")[0])
    print(f"| Lee's frame limit load, arc length | {2 * lam:.6f} | {LEE_LIMIT:.6f} | {abs(2 * lam / LEE_LIMIT - 1):.1e} | "
          f"{path['segment_elements'].tolist()} | {cpu:.2f} |")


if __name__ == "__main__":
    {"calibrate": calibrate, "defaults": defaults}[sys.argv[1] if len(sys.argv) > 1 else "defaults"]()
