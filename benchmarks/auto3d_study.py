"""Convergence of ``segment_elements="auto"`` in 3D at large deformation (docs/nonlinear.md,
"3D"): fixed element counts and ``auto`` against an independent or refined reference.

* a cantilever along a skew axis under a skew tip force and a tip moment (bent and
  twisted by about a radian) against the Kirchhoff rod by shooting
  (tests/independent_rod3d.py);
* a pinned column free to buckle in any direction at 1.5 P_E against the elastica's
  end shortening;
* simple shear of a diluted welded simple-cubic lattice and of a diluted hinged FCC
  lattice to strain 0.5 against 16 elements per segment (fewer where a segment
  reaches the shortest element, ``femnet.nonlinear.segments.max_elements``).

Run: ``python benchmarks/auto3d_study.py`` (prints markdown tables).
"""

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from femnet.io.problemfile import problem_from_dict  # noqa: E402
from femnet.nonlinear.problem import solve_problem_nonlinear  # noqa: E402
from femnet.nonlinear.shear import shear_run, strain_steps  # noqa: E402
from independent_rod3d import rod_tip  # noqa: E402
from test_nonlinear_benchmarks import PE, elastica_shortening  # noqa: E402

COUNTS = (1, 2, 4, 8, "auto")


def cantilever():
    t = np.array([0.3, 0.9, -0.3]) / np.linalg.norm([0.3, 0.9, -0.3])
    F, M = np.array([1.5, -2.0, 1.0]), np.array([0.4, 0.8, -0.6])
    u, psi, _ = rod_tip(t, F, M)
    doc = {"femnet_problem": 1, "dim": 3, "nodes": [[0, 0, 0], list(t)], "fibres": [{"nodes": [0, 1]}],
           "material": {"mu": 1e6, "kappa": 1.0, "kappa_t": 2 / 3},
           "supports": [{"node": 0, "fix": ["x", "y", "z", "theta"]}],
           "loads": [{"node": 1, "force": list(F)}, {"node": 1, "fibre": 0, "moment": list(M)}]}
    print("| elements | tip displacement error | tip rotation error | error estimate | seconds |")
    print("|---|---|---|---|---|")
    for c in COUNTS:
        t0 = time.perf_counter()
        sol, path = solve_problem_nonlinear(problem_from_dict(doc), segment_elements=c)
        du = np.abs(sol.displacement[1] - u).max() / np.abs(u).max()
        dr = np.abs(sol.rotation[0, 1] - psi).max() / np.abs(psi).max()
        n = int(path["segment_elements"][0])
        print(f"| {c if c != 'auto' else f'auto ({n})'} | {du:.1e} | {dr:.1e} | {path['path_error'][-1]:.1e} "
              f"| {time.perf_counter() - t0:.1f} |")


def column():
    doc = {"femnet_problem": 1, "dim": 3, "nodes": [[0, 0, 0], [1, 0, 0]], "fibres": [{"nodes": [0, 1]}],
           "material": {"mu": 1e6, "kappa": 1.0},
           "supports": [{"node": 0, "fix": ["x", "y", "z"]}, {"node": 1, "fix": ["y", "z"]}],
           "loads": [{"node": 1, "force": [-1.5 * PE, 0.0, 0.0]}]}
    ref = elastica_shortening(1.5)
    print("| elements | shortening error | error estimate | seconds |")
    print("|---|---|---|---|")
    for c in COUNTS:
        t0 = time.perf_counter()
        try:
            sol, path = solve_problem_nonlinear(problem_from_dict(doc), segment_elements=c)
        except Exception as exc:                     # a fixed count that cannot buckle says so
            print(f"| {c} | refused: {str(exc)[:80]}... | | |")
            continue
        n = int(path["segment_elements"][0])
        print(f"| {c if c != 'auto' else f'auto ({n})'} | {-sol.displacement[1, 0] / ref - 1:.1e} "
              f"| {path['path_error'][-1]:.1e} | {time.perf_counter() - t0:.1f} |")


def shear(lat, l_b):
    g = strain_steps(0.5, 10)
    runs = {c: shear_run(0.0, None, 3, g, lattice=lat, l_b=l_b, segment_elements=c) for c in (*COUNTS, 16)}
    print(f"{lat}, l_b = {l_b}, seed 3, 10 geometric steps to 0.5\n")
    ref = runs[16].values
    print("| elements | stress error | modulus error | normal stress error | elements used | seconds |")
    print("|---|---|---|---|---|---|")
    for c in COUNTS:
        r = runs[c]
        e = [abs(r.values[k][-1] / ref[k][-1] - 1) for k in ("stress", "modulus", "normal_stress")]
        print(f"| {c} | {e[0]:.1e} | {e[1]:.1e} | {e[2]:.1e} | {r.n_elements} | {r.seconds:.1f} |")
    print(f"(reference: 16 elements per segment, {runs[16].n_elements} elements; stress "
          f"{ref['stress'][-1]:.6g}, modulus {ref['modulus'][-1]:.6g}, normal stress "
          f"{ref['normal_stress'][-1]:.6g}, buckled {ref['buckled'][-1]:g} at strain 0.5)")


if __name__ == "__main__":
    for name, f in (("cantilever", cantilever), ("column", column),
                    ("shear SC", lambda: shear(dict(kind="sc", cells=4, crosslinks="welded", p=0.85), 0.1)),
                    ("shear FCC", lambda: shear(dict(kind="fcc", cells=2, crosslinks="hinged", p=0.7), 0.1))):
        print(f"\n### {name}\n")
        f()
