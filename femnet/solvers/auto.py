"""The automatic solver choice ``auto``: CHOLMOD or AMG-CG from the system's
dimension, size, number of right-hand sides and the memory.

In 2D ``auto`` is CHOLMOD (:class:`~femnet.solvers.direct.DirectSolver`
with ``backend="cholmod"``, bit-identical to ``("cholmod", options)``): its
factor grows like ``n log n`` and it is the fastest there at every size
measured (docs/performance.md).  In 3D the factor grows like ``n^1.5`` in
memory and faster in time, while AMG-CG's iterations grow slowly, so
``auto`` takes AMG-CG (:class:`~femnet.solvers.amg.AMGSolver`, the rigid-body
modes ``B`` as near-null space, the same relative residual ``tol``) from
:func:`crossover_dofs` dofs on, and below it wherever the direct factor's
estimated peak memory (:func:`~femnet.solvers.memory.solver_bytes`) is more
than the available memory.  CHOLMOD factors once for any number of columns,
AMG pays per column, so the crossover grows with the columns: measured in
docs/3d.md ("Automatic solver choice") on lattices and random rods for 1 and
6 right-hand sides.  The dimension is read from the matrix's dof positions
(``K.coords``, (n, dim)); a matrix without them is taken as 2D.
"""

from femnet.errors import FemnetError
from femnet.solvers import amg as _amg  # noqa: F401  (registers "amg")
from femnet.solvers import direct as _direct  # noqa: F401  (registers "cholmod")
from femnet.solvers.base import SOLVERS, register
from femnet.solvers.memory import available_bytes, solver_bytes

#: the automatic choice as a solver of :func:`~femnet.solvers.base.make_solver`
AUTO_SOLVER = ("auto", {})
#: 3D dofs from which AMG-CG is faster than CHOLMOD for one right-hand side
AMG_MIN_DOFS_3D = 40000
#: the crossover grows like ``columns ** AMG_COLUMNS_EXPONENT`` (docs/3d.md)
AMG_COLUMNS_EXPONENT = 0.5


def crossover_dofs(columns=1):
    """3D dofs from which ``auto`` takes AMG-CG for ``columns`` right-hand sides."""
    return AMG_MIN_DOFS_3D * float(columns) ** AMG_COLUMNS_EXPONENT


def choose(n_dof, dim, columns=1, available=None):
    """``"cholmod"`` or ``"amg"`` for a system of ``n_dof`` dofs in ``dim``
    dimensions solved for ``columns`` right-hand sides; ``available`` bytes
    of memory (default :func:`~femnet.solvers.memory.available_bytes`; not
    checked where unknown)."""
    if not (isinstance(columns, int) and columns >= 1):
        raise FemnetError(f"argument columns: expected a positive integer, got {columns!r}")
    if dim != 3:
        return "cholmod"
    if n_dof >= crossover_dofs(columns):
        return "amg"
    avail = available_bytes() if available is None else float(available)
    return "amg" if avail is not None and solver_bytes(n_dof, "cholmod", dim) > avail else "cholmod"


def resolve(K, options):
    """The concrete ``(name, options)`` that ``("auto", options)`` is for ``K`` (n, n).

    ``options``: ``columns`` (right-hand sides expected, default 1; the bulk
    tensor: 6 in 3D), ``available`` (bytes, :func:`choose`), ``B`` (AMG's
    near-null space, (n, 6) or a function returning it, called only if AMG
    is chosen; None: constants), ``maxiter`` (AMG-CG's iteration cap),
    ``tol`` (the relative residual of either); the others go to the direct
    solver.
    """
    opts = dict(options)
    columns, available = opts.pop("columns", 1), opts.pop("available", None)
    B, maxiter = opts.pop("B", None), opts.pop("maxiter", None)
    coords = getattr(K, "coords", None)
    dim = 2 if coords is None else coords.shape[1]
    if choose(K.shape[0], dim, columns, available) == "cholmod":
        return "cholmod", opts
    amg = {"B": B() if callable(B) else B}
    amg.update({k: v for k, v in (("tol", opts.get("tol")), ("maxiter", maxiter)) if v is not None})
    return "amg", amg


def auto_solver(K, **options):
    """The solver :func:`resolve` names for ``K``."""
    name, opts = resolve(K, options)
    return SOLVERS[name](K, **opts)


register("auto", auto_solver)
