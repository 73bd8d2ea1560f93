"""Common solver interface and factory."""

from dataclasses import dataclass, field

import numpy as np

from femnet.errors import FemnetError

#: default relative residual every solution must reach
TOL = 1e-10
#: the default solver of every pipeline, chosen from the measurements in docs/performance.md
DEFAULT_SOLVER = ("cholmod", {})


@dataclass
class SolveInfo:
    """What a solve did: method, per-column relative residual, iterations, timings."""

    method: str
    residual: np.ndarray
    iterations: np.ndarray        #: per column: direct, certificate passes; AMG, CG iterations
    t_factor: float = 0.0
    t_solve: float = 0.0
    refinements: int = 0          #: correction solves of iterative refinement (0: first solve kept)
    min_eig: float = np.nan       #: estimate of the smallest eigenvalue of D K D
    history: list = field(default_factory=list)  #: AMG-CG residual histories
    residual_l2: np.ndarray | None = None  #: scaled 2-norm residual (see residuals)
    ordering: str = ""            #: fill-reducing ordering of a direct factor (amd, nd)

    def summary(self):
        return (f"{self.method}: residual {np.max(self.residual):.2e}, "
                f"iterations {int(np.max(self.iterations)) if len(self.iterations) else 0}, "
                f"refinements {self.refinements}, factor {self.t_factor * 1e3:.1f} ms, "
                f"solve {self.t_solve * 1e3:.1f} ms")


def as_columns(B, n):
    """``(B2 (n, k) float, was_vector)`` for a right-hand side (n,) or (n, k)."""
    B = np.asarray(B, dtype=float)
    return B.reshape(n, -1), B.ndim == 1


def energy_residuals(B, X, R=None, dX=None, W=None):
    r"""Per-column relative residual in the energy norm,
    :math:`\|r\|_{K^{-1}} / \|b\|_{K^{-1}} = \sqrt{r^T K^{-1} r \,/\, b^T x}`.

    ``r^T K^{-1} r`` comes from ``R = B - K X`` and one refinement correction
    ``dX = K^{-1} R``, or from ``W = L^{-1} P D R``, the forward half of a solve
    with the factor ``D K D = P^T L L^T P`` (``r^T K^{-1} r = |w|^2``).  For an
    SPD system this *is* the relative error of ``x`` in the energy norm
    ``||e||_K / ||x||_K``: it is dimensionless, independent of the units of
    forces and torques, and, unlike a 2-norm residual, it is not floored at
    ``eps * cond(K)`` by the rounding of ``K x`` (its floor is about
    ``eps * sqrt(cond)``), so stiff and soft networks alike can be held to
    1e-10.  Columns with ``b = 0`` give 0.
    """
    num = np.einsum("ij,ij->j", W, W) if W is not None else np.abs(np.einsum("ij,ij->j", R, dX))
    den = np.abs(np.einsum("ij,ij->j", B, X))
    return np.sqrt(num / np.where(den > 0, den, 1.0)) * (den > 0)


def residuals(K, X, B, d, R=None):
    r"""Per-column scaled relative residual :math:`\|D(b - Kx)\| / \|D b\|`.

    ``D = diag(K)^{-1/2}`` (the solver's symmetric scaling).  The frame's
    residual mixes forces and torques, whose sizes depend on the length unit;
    weighting each equation by its own stiffness makes the measure
    dimensionless and unit-independent (it is the residual of the scaled
    system ``D K D y = D b`` that the factorization actually solves).
    Zero columns give 0.  ``R = B - K X`` may be passed if already formed.
    """
    R = (B - K @ X if R is None else R) * d[:, None]
    nb = np.linalg.norm(B * d[:, None], axis=0)
    return np.linalg.norm(R, axis=0) / np.where(nb > 0, nb, 1.0)


#: solver factories by name, ``factory(K, **options)``; filled by the solver
#: modules (:mod:`femnet.solvers.direct`, :mod:`femnet.solvers.amg`) when
#: :mod:`femnet.solvers` is imported, so this module imports none of them
SOLVERS = {}


def register(name, factory):
    """Make ``factory(K, **options)`` available to :func:`make_solver` as ``name``."""
    SOLVERS[name] = factory


def make_solver(K, method=DEFAULT_SOLVER):
    """Build a solver for symmetric positive definite ``K`` from ``(name, options)``.

    Names: ``cholmod`` (cvxopt's CHOLMOD, default), ``cholespy`` (cholespy's
    CHOLMOD), ``superlu`` (scipy), ``amg`` (pyamg smoothed aggregation + CG),
    ``auto`` (CHOLMOD, or in 3D AMG-CG above the measured crossover or where
    the factor would not fit in memory: :mod:`femnet.solvers.auto`).
    Direct solvers take ``ordering`` (``auto`` | ``amd`` | ``nd``, see
    :mod:`femnet.solvers.ordering`) among their options.
    """
    if isinstance(method, str):
        method = (method, {})
    name, opts = method
    if name not in SOLVERS:
        raise FemnetError(f"unknown solver {name!r} (choose {', '.join(SOLVERS)})")
    return SOLVERS[name](K, **opts)
