"""Problem files at scale: read + solve time against the factorization alone.

A periodic random fibre network with about ``segments`` segments is written
as a problem file (a macroscopic shear plus one point force, so every code
path is used); then it is read, validated, solved and its member forces
computed, and the same stiffness is factored alone by a bare CHOLMOD call
(cvxopt, same scaling) for comparison.  Crosslinks are welded (no hinged
sub-cluster mechanisms) and segments shorter than :data:`MIN_LENGTH` are
contracted (``--min-segment``), as the generators do by default.
"""

import os
import tempfile
import time

import numpy as np


#: contraction threshold (1e-3 of the median segment, as the generators use 1e-3 l_c):
#: at this density a few crossings lie 1e-6 apart, numerically singular as given
MIN_LENGTH = 1e-4


def problem_scale(segments=100_000, seed=0, repeat=3):
    """Rows: stage, seconds (median of ``repeat``), ratio to the bare factorization."""
    from cvxopt import cholmod

    from femnet.problem import Problem, solve
    from femnet.problem.contract import contract
    from femnet.problem.fibres import problem_from_fibres
    from femnet.problem.linear import prepare
    from femnet.solvers.direct import cholmod_matrix

    rng = np.random.default_rng(seed)
    # L = 1 sticks, 12 per unit area (2q/pi = 7.6 crossings each): ~80 segments per unit area
    W = float(np.sqrt(segments / 80.0))
    n = int(round(12.0 * W * W))
    c, a = rng.random((n, 2)) * W, rng.random(n) * np.pi
    t = np.column_stack([np.cos(a), np.sin(a)])
    prob = problem_from_fibres([np.array([ci - 0.5 * ti, ci + 0.5 * ti]) for ci, ti in zip(c, t)],
                               box=[W, W], kappa=1e-4, joint="welded")
    prob.strain = np.array([[0.0, 0.005], [0.005, 0.0]])
    prob.force[0] = [1e-3, 0.0]
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "big.json")
        prob.write(path)
        size = os.path.getsize(path)
        t_read, t_solve, t_fact, t_stage = [], [], [], []
        for _ in range(repeat):
            t0 = time.perf_counter()
            p = Problem.read(path)
            t1 = time.perf_counter()
            sol = solve(p, min_length=MIN_LENGTH)
            t2 = time.perf_counter()
            t_read.append(t1 - t0)
            t_stage.append(sol.info.t_factor)
            t_solve.append(t2 - t1)
            # the bare factorization of the same (contracted, held) stiffness
            p = contract(p, MIN_LENGTH)[0]
            K = prepare(p)[0].system
            A = cholmod_matrix(K, 1.0 / np.sqrt(K.diagonal()))
            t3 = time.perf_counter()
            F = cholmod.symbolic(A)
            cholmod.numeric(A, F)
            t_fact.append(time.perf_counter() - t3)
    f = float(np.median(t_fact))
    med = lambda x: float(np.median(x))
    return [
        {"stage": "problem", "value": f"{p.n_segments} segments, {p.n_nodes} nodes, {K.n_dof} dofs, {size / 1e6:.1f} MB"},
        {"stage": "read + validate", "seconds": med(t_read), "x_factor": med(t_read) / f},
        {"stage": "solve (assemble, factor, refine, forces)", "seconds": med(t_solve), "x_factor": med(t_solve) / f},
        {"stage": "read + solve", "seconds": med(t_read) + med(t_solve), "x_factor": (med(t_read) + med(t_solve)) / f},
        {"stage": "  of which femnet's factor stage (matrix, ordering, symbolic, numeric)",
         "seconds": med(t_stage), "x_factor": med(t_stage) / f},
        {"stage": "bare CHOLMOD factorization (AMD, symbolic + numeric)", "seconds": f, "x_factor": 1.0},
        {"stage": "residual", "value": f"{sol.residual:.1e}"},
    ]
