"""Sparse direct solvers with symmetric scaling, refinement and checks.

The matrix is scaled symmetrically, ``D K D`` with ``D = diag(K)^{-1/2}``, so
that ultra-stiff short segments and ultra-soft bending modes share one scale
(pivots are then O(1) for a healthy network).  After the triangular solves
iterative refinement runs at least once: it forms the residual and its
correction, which together give the relative residual in the energy norm
(:func:`~femnet.solvers.base.energy_residuals`), and repeats until that meets
``tol``.  A floppy mode (zero-energy mechanism that
pruning cannot see) is detected by one inverse-iteration step on a fixed
random vector solved together with the loads: its Rayleigh quotient bounds
the smallest eigenvalue of ``D K D`` from above.
"""

import time

import numpy as np
import scipy.sparse as sp

from femnet.errors import FloppyNetworkError, IllConditionedError
from femnet.solvers.base import TOL, SolveInfo, as_columns, energy_residuals, residuals

#: smallest eigenvalue of D K D below which a network counts as floppy
FLOPPY_TOL = 1e-14


class DirectSolver:
    """Factor once, solve many right-hand sides.

    Parameters
    ----------
    K : sparse (n, n) symmetric positive definite
    backend : ``cholmod`` (cvxopt's CHOLMOD, the default; falls back to
        ``cholespy``, then ``superlu``, if it cannot be imported) |
        ``cholespy`` (cholespy's CHOLMOD) | ``superlu`` (scipy)
    tol : float
        required relative residual.
    max_refine : int
        iterative refinement steps allowed.
    check_floppy : bool
        add one random probe column to detect zero-energy modes.
    """

    def __init__(self, K, backend="cholmod", tol=TOL, max_refine=4, check_floppy=True,
                 floppy_tol=FLOPPY_TOL):
        t0 = time.perf_counter()
        self.K = K if hasattr(K, "triplets") else sp.csr_matrix(K)
        self.n = K.shape[0]
        self.backend = backend
        self.tol, self.max_refine = tol, max_refine
        self.check_floppy, self.floppy_tol = check_floppy, floppy_tol
        diag = self.K.diagonal()
        if np.any(diag <= 0):
            raise FloppyNetworkError(f"{int(np.sum(diag <= 0))} degrees of freedom have no stiffness")
        self.d = 1.0 / np.sqrt(diag)
        if backend == "cholmod":
            backend = self.backend = _available_cholmod()
        rows, cols, vals = _triplets(self.K, lower=backend == "cholmod")
        vals = vals * self.d[rows] * self.d[cols]
        try:
            self._solve = _BACKENDS[backend](rows, cols, vals, self.n)
        except _NotPD as exc:
            raise FloppyNetworkError(f"stiffness matrix not positive definite ({exc}): floppy network") from None
        self.t_factor = time.perf_counter() - t0

    def solve(self, B):
        """Solve ``K X = B``; ``B`` (n,) or (n, k).  Returns ``(X, SolveInfo)``."""
        t0 = time.perf_counter()
        B2, vec = as_columns(B, self.n)
        k = B2.shape[1]
        rhs = B2 * self.d[:, None]
        if self.check_floppy:
            z = np.random.default_rng(12345).standard_normal(self.n)
            rhs = np.column_stack([rhs, z])
        Y = self._solve(rhs)
        min_eig = np.nan
        if self.check_floppy:
            y = Y[:, -1]
            min_eig = float(z @ y / (y @ y))
            Y = Y[:, :k]
            if not np.isfinite(min_eig) or min_eig < self.floppy_tol:
                raise FloppyNetworkError(
                    f"stiffness matrix is numerically singular (smallest scaled eigenvalue "
                    f"<= {min_eig:.1e}): a floppy sub-network, or ultra-short segments "
                    "(raise min_segment)")
        X = Y * self.d[:, None]
        # refinement: each pass forms r = b - K x and the correction K^-1 r,
        # which also gives the energy-norm residual r^T K^-1 r (see residuals).
        # Residuals are formed in double precision first; if that stalls above
        # tol (its rounding floor is ~eps*cond), in extended precision
        # (mixed-precision refinement), which reaches the double-precision floor.
        steps = 0
        while True:
            extended = steps > self.max_refine
            R = _extended_residual(self.K, X, B2) if extended else B2 - self.K @ X
            dX = self._solve(R * self.d[:, None]) * self.d[:, None]
            res = energy_residuals(R, dX, B2, X)
            res_l2 = residuals(self.K, X, B2, self.d, R=R)
            X += dX
            steps += 1
            if np.max(res, initial=0) <= self.tol or steps > 2 * self.max_refine + 1:
                break
        info = SolveInfo(self.backend, res, np.full(k, steps), self.t_factor,
                         time.perf_counter() - t0, steps, min_eig, residual_l2=res_l2)
        if np.max(res, initial=0) > self.tol or not np.all(np.isfinite(X)):
            raise IllConditionedError(
                f"direct solve reached relative residual {np.max(res):.1e} > {self.tol:.0e} "
                f"after {steps} refinements: ill-conditioned network")
        return (X[:, 0] if vec else X), info


class _NotPD(Exception):
    pass


def _extended_residual(K, X, B):
    """``B - K X`` computed in ``np.longdouble``, rounded to double."""
    if hasattr(K, "matvec_extended"):
        KX = K.matvec_extended(X)
    else:
        KX = K.astype(np.longdouble) @ X.astype(np.longdouble)
    return np.asarray(B.astype(np.longdouble) - KX, dtype=float)


def _triplets(K, lower):
    """COO triplets of an element system or a scipy matrix (duplicates allowed)."""
    if hasattr(K, "triplets"):
        return K.triplets(lower=lower)
    c = K.tocoo()
    keep = c.row >= c.col if lower else slice(None)
    return c.row[keep], c.col[keep], c.data[keep]


def _cholespy(rows, cols, vals, n):
    import cholespy
    try:
        f = cholespy.CholeskySolverD(n, rows.astype(np.int32), cols.astype(np.int32),
                                     np.ascontiguousarray(vals), cholespy.MatrixType.COO)
    except ValueError as exc:
        raise _NotPD(str(exc)) from None

    def solve(B):
        B = np.ascontiguousarray(B)
        X = np.zeros_like(B)
        f.solve(B, X)
        return X
    return solve


def _cvxopt(rows, cols, vals, n):
    from cvxopt import cholmod, matrix, spmatrix
    # cvxopt sums duplicate triplets and reads the lower triangle
    A = spmatrix(matrix(vals), matrix(rows.astype(np.int64)), matrix(cols.astype(np.int64)), (n, n))
    try:
        F = cholmod.symbolic(A)
        cholmod.numeric(A, F)
    except ArithmeticError as exc:
        raise _NotPD(str(exc)) from None

    def solve(B):
        X = matrix(np.asfortranarray(B, dtype=float))
        cholmod.solve(F, X)
        return np.array(X).reshape(B.shape)
    return solve


def _superlu(rows, cols, vals, n):
    from scipy.sparse.linalg import splu
    A = sp.csc_matrix((vals, (rows, cols)), shape=(n, n))
    try:
        lu = splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                  options=dict(SymmetricMode=True))
    except RuntimeError as exc:
        raise _NotPD(str(exc)) from None
    return lu.solve


_BACKENDS = {"cholmod": _cvxopt, "cholespy": _cholespy, "superlu": _superlu}


def _available_cholmod():
    """cvxopt's CHOLMOD (measured fastest, docs/performance.md), else cholespy, else SuperLU."""
    import importlib.util
    for name, module in (("cholmod", "cvxopt"), ("cholespy", "cholespy")):
        if importlib.util.find_spec(module) is not None:
            return name
    return "superlu"
