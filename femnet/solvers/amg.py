"""pyamg smoothed-aggregation preconditioned CG for the frame.

The near-null space ``B`` holds the frame's rigid-body modes: the two
translations (rotation dofs 0) and the in-plane rotation (translation dofs
``(-y, x)``, every rotation dof 1).  Smoothing is symmetric (symmetric
Gauss-Seidel pre and post) so the preconditioner is SPD and CG applies.
The coarsest level is factored sparsely (pyamg's default dense ``pinv`` of a
~1000-unknown coarse grid took seconds here).  Every residual history is
kept; convergence is judged on the true (scaled) residual.

No solve runs unbounded: CG stops at ``maxiter`` iterations (default
:func:`iteration_bound`, from the size), and from :data:`STALL_FROM`
iterations on, every :data:`STALL_EVERY`, it is stopped where the rate of
the second half of its residual history (:func:`predicted_iterations`)
needs more than :data:`STALL_MARGIN` times ``maxiter`` (a plateau: an
infinite prediction).  Either way the solve ends with one line,
:class:`~femnet.errors.IllConditionedError`, naming the iterations, the
residual reached and the target.
"""

import time

import numpy as np
import scipy.sparse as sp

from femnet.errors import FemnetError, IllConditionedError
from femnet.solvers.base import TOL, SolveInfo, as_columns, register, residuals

#: CG iterations per cube root of the dofs allowed by default (:func:`iteration_bound`):
#: measured 2D networks need 10-16 (196 at 8k dofs, 454 at 70k, about 1420 at
#: 779k; docs/performance.md), welded 3D lattices 1.5-4 (23-54 up to 4e5 dofs)
ITERATIONS_PER_CBRT = 40
#: the smallest default iteration bound
MIN_ITERATIONS = 200
#: the guard predicts the iterations from this many on, and every ``STALL_EVERY`` after
STALL_FROM, STALL_EVERY = 20, 10
#: a solve is stopped where its recent rate predicts more than this many times its bound
#: (the prediction of a converging 2D solve overshoots by up to 3x: 1328 at iteration
#: 160 of a 454-iteration solve, disc R = 3 L)
STALL_MARGIN = 2.0


def iteration_bound(n_dof):
    """Default CG iteration cap for ``n_dof`` unknowns:
    ``max(MIN_ITERATIONS, ITERATIONS_PER_CBRT n^(1/3))`` (2.5x the slowest measured)."""
    return int(round(max(MIN_ITERATIONS, ITERATIONS_PER_CBRT * float(n_dof) ** (1.0 / 3.0))))


def predicted_iterations(history, tol):
    """CG iterations to reach the relative residual ``tol`` at the mean rate
    of the second half of ``history`` (residual norms, ``history[0]`` the
    initial one): ``k + log(tol h_0 / h_k) / log(rate)``, infinite where
    the residual did not fall over that half.  Early iterations of a
    stalling solve fall fast (random rods: 1e-3 in 15), so only the recent
    rate tells a stall from a slow start."""
    h = np.asarray(history, dtype=float)
    k = len(h) - 1
    if k < 2:
        raise FemnetError(f"argument history: needs at least 3 residuals, got {len(h)}")
    rate = (h[k] / h[k // 2]) ** (1.0 / (k - k // 2))
    if not rate < 1.0:
        return np.inf
    return k + max(np.log(tol * h[0] / h[k]) / np.log(rate), 0.0)


def hopeless(history, tol, cap):
    """True at iteration ``STALL_FROM`` and every ``STALL_EVERY`` after where
    :func:`predicted_iterations` exceeds ``cap``."""
    k = len(history) - 1
    return (k >= STALL_FROM and (k - STALL_FROM) % STALL_EVERY == 0
            and predicted_iterations(history, tol) > cap)


class AMGSolver:
    """Smoothed-aggregation AMG preconditioned CG.

    Parameters
    ----------
    K : sparse SPD matrix
    B : (n, k) near-null space (e.g. :func:`femnet.frame.nullspace.rigid_body_modes`);
        None: constants
    tol : relative residual target
    maxiter : CG iteration cap (default :func:`iteration_bound` of the size)
    amg : dict of extra options for ``pyamg.smoothed_aggregation_solver``
    scale : symmetric diagonal scaling before building the hierarchy
    ordering : accepted for the direct solvers' interface; AMG has no factor to order
    give_up : optional ``give_up(history) -> bool``, called after every CG
        iteration with the residual norms so far (``history[0]`` the initial
        one); True stops the solve with :class:`~femnet.errors.IllConditionedError`
        (e.g. :func:`femnet.solvers.auto.stalls`); besides the built-in guard
        (:func:`hopeless` with ``STALL_MARGIN * maxiter``)
    note : appended to the one-line message of a solve that stops short
    """

    def __init__(self, K, B=None, tol=TOL, maxiter=None, amg=None, scale=True, ordering=None,
                 give_up=None, note=""):
        import pyamg
        t0 = time.perf_counter()
        self.K = sp.csr_matrix(K.csr() if hasattr(K, "csr") else K)
        self.n = K.shape[0]
        self.maxiter = iteration_bound(self.n) if maxiter is None else int(maxiter)
        self.tol, self.give_up, self.note = tol, give_up, note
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
                              residuals=h, callback=self._check(h))
            X[:, j] = y * self.d
            its.append(len(h) - 1)
            hist.append(h)
        res = residuals(self.K, X, B2, self.d)
        info = SolveInfo("amg", res, np.array(its), self.t_factor, time.perf_counter() - t0,
                         history=hist)
        if np.max(res, initial=0) > self.tol:
            raise IllConditionedError(
                f"AMG-CG reached relative residual {np.max(res):.1e} > {self.tol:.0e} "
                f"in {max(its)} iterations (bound {self.maxiter}){self.note}")
        return (X[:, 0] if vec else X), info

    def _check(self, h):
        """CG's callback: pyamg appends the residual norm to ``h`` before it calls it."""
        def check(_x):
            if self.give_up is not None and self.give_up(h):
                raise IllConditionedError(
                    f"AMG-CG given up after {len(h) - 1} iterations at relative residual "
                    f"{h[-1] / h[0]:.1e} (target {self.tol:.0e}){self.note}")
            if hopeless(h, self.tol, STALL_MARGIN * self.maxiter):
                raise IllConditionedError(
                    f"AMG-CG stopped after {len(h) - 1} iterations at relative residual "
                    f"{h[-1] / h[0]:.1e} (target {self.tol:.0e}): its rate over the last "
                    f"{len(h) // 2} iterations would need more than {STALL_MARGIN:g} x its bound "
                    f"of {self.maxiter}{self.note}")
        return check


register("amg", AMGSolver)
