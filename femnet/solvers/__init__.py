"""Linear solvers for the frame stiffness matrix.

Solver factories follow pyamg's convention: a solver is named by
``(name, options)``, e.g. ``("cholmod", {})``, ``("superlu", {})`` or
``("amg", {"tol": 1e-10})``.  Every solve checks its own relative residual
and returns it: direct solves in the energy norm
(:func:`~femnet.solvers.base.energy_residuals`), AMG-CG in the diagonally
scaled 2-norm (:func:`~femnet.solvers.base.residuals`); a direct solve whose
residual is above ``tol`` is refined until it meets it.  A solve that cannot
meet it raises :class:`~femnet.errors.IllConditionedError`, a singular
(floppy) matrix :class:`~femnet.errors.FloppyNetworkError`.
"""

from femnet.solvers.base import SolveInfo, make_solver
from femnet.solvers.direct import DirectSolver
from femnet.solvers import amg as _amg  # noqa: F401  (registers "amg")
from femnet.solvers import auto as _auto  # noqa: F401  (registers "auto")
from femnet.solvers import petsc as _petsc  # noqa: F401  (registers "petsc"; petsc4py on first use)

__all__ = ["SolveInfo", "make_solver", "DirectSolver"]
