"""pyamg smoothed-aggregation preconditioned CG for the frame.

The near-null space ``B`` holds the frame's rigid-body modes: the two
translations (rotation dofs 0) and the in-plane rotation (translation dofs
``(-y, x)``, every rotation dof 1).  Smoothing is symmetric (symmetric
Gauss-Seidel pre and post) so the preconditioner is SPD and CG applies.
The coarsest level is factored sparsely (pyamg's default dense ``pinv`` of a
~1000-unknown coarse grid took seconds here).  Every residual history is
kept; convergence is judged on the true (scaled) residual.
"""

import time

import numpy as np
import scipy.sparse as sp

from femnet.errors import IllConditionedError
from femnet.solvers.base import TOL, SolveInfo, as_columns, register, residuals


class AMGSolver:
    """Smoothed-aggregation AMG preconditioned CG.

    Parameters
    ----------
    K : sparse SPD matrix
    B : (n, k) near-null space (e.g. :func:`femnet.frame.nullspace.rigid_body_modes`);
        None: constants
    tol : relative residual target, maxiter : CG iteration cap
    amg : dict of extra options for ``pyamg.smoothed_aggregation_solver``
    scale : symmetric diagonal scaling before building the hierarchy
    ordering : accepted for the direct solvers' interface; AMG has no factor to order
    give_up : optional ``give_up(history) -> bool``, called after every CG
        iteration with the residual norms so far (``history[0]`` the initial
        one); True stops the solve with :class:`~femnet.errors.IllConditionedError`
        (e.g. :func:`femnet.solvers.auto.stalls`)
    """

    def __init__(self, K, B=None, tol=TOL, maxiter=5000, amg=None, scale=True, ordering=None,
                 give_up=None):
        import pyamg
        t0 = time.perf_counter()
        self.K = sp.csr_matrix(K.csr() if hasattr(K, "csr") else K)
        self.n = K.shape[0]
        self.tol, self.maxiter, self.give_up = tol, maxiter, give_up
        self.d = 1.0 / np.sqrt(self.K.diagonal()) if scale else np.ones(self.n)
        D = sp.diags(self.d)
        self.Ks = (D @ self.K @ D).tocsr()
        Bs = None if B is None else B / self.d[:, None]
        opts = dict(symmetry="symmetric", strength="symmetric",
                    presmoother=("gauss_seidel", {"sweep": "symmetric"}),
                    postsmoother=("gauss_seidel", {"sweep": "symmetric"}),
                    max_coarse=500, coarse_solver="splu")
        opts.update(amg or {})
        self.ml = pyamg.smoothed_aggregation_solver(self.Ks, B=Bs, **opts)
        self.t_factor = time.perf_counter() - t0

    def solve(self, B):
        t0 = time.perf_counter()
        B2, vec = as_columns(B, self.n)
        X = np.zeros_like(B2)
        its, hist = [], []
        for j in range(B2.shape[1]):  # columns: a handful of load cases, not elements
            b = B2[:, j] * self.d
            h = []
            if not np.any(b):
                its.append(0); hist.append(h)
                continue
            y = self.ml.solve(b, tol=self.tol, maxiter=self.maxiter, accel="cg",
                              residuals=h, callback=None if self.give_up is None else self._check(h))
            X[:, j] = y * self.d
            its.append(len(h) - 1)
            hist.append(h)
        res = residuals(self.K, X, B2, self.d)
        info = SolveInfo("amg", res, np.array(its), self.t_factor, time.perf_counter() - t0,
                         history=hist)
        if np.max(res, initial=0) > self.tol:
            raise IllConditionedError(
                f"AMG-CG reached relative residual {np.max(res):.1e} > {self.tol:.0e} "
                f"in {max(its)} iterations")
        return (X[:, 0] if vec else X), info

    def _check(self, h):
        """CG's callback: pyamg appends the residual norm to ``h`` before it calls it."""
        def check(_x):
            if self.give_up(h):
                raise IllConditionedError(
                    f"AMG-CG given up after {len(h) - 1} iterations at relative residual "
                    f"{h[-1] / h[0]:.1e} (target {self.tol:.0e})")
        return check


register("amg", AMGSolver)
