"""What the benchmarks measure against: the reference network, its load
cases and a bare CHOLMOD factor + solve of the same stiffness."""

import time

import numpy as np

#: the reference network (the paper's L/l_c = 29.1, lambda/L = 0.191)
REF = dict(L_over_lc=29.1, lam=0.191)
#: the load cases of an ensemble network: force along and across n, dipole
LOADS = [("monopole", {"angle": 0}), ("monopole", {"angle": 90}), ("dipole", {})]


def bare_cvxopt(K, B):
    """Seconds of a bare CHOLMOD (cvxopt, AMD) factor-and-solve of the stiffness
    ``K`` (an element system with ``triplets``, diagonally pre-scaled as the
    solver does) with the right-hand sides ``B`` (n_dof, k): the reference time
    of the direct-path ratios (triplet conversion not timed)."""
    from cvxopt import cholmod, matrix, spmatrix
    d = 1 / np.sqrt(K.diagonal())
    r, c, v = K.triplets(lower=True)
    v = v * d[r] * d[c]
    Iv, Jv, Vv = matrix(r.astype(np.int64)), matrix(c.astype(np.int64)), matrix(v)
    b = matrix(np.asfortranarray(B * d[:, None]))
    t0 = time.perf_counter()
    A = spmatrix(Vv, Iv, Jv, K.shape)
    F = cholmod.symbolic(A)
    cholmod.numeric(A, F)
    cholmod.solve(F, b)
    return time.perf_counter() - t0
