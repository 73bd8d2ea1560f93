"""The automatic solver choice ``auto``: CHOLMOD or AMG-CG from the system's
dimension, size, number of right-hand sides and the memory.

In 2D ``auto`` is CHOLMOD (:class:`~femnet.solvers.direct.DirectSolver`
with ``backend="cholmod"``, bit-identical to ``("cholmod", options)``): its
factor grows like ``n log n`` and it is the fastest there at every size
measured (docs/performance.md).  In 3D the factor grows like ``n^1.5`` in
memory and about ``n^2`` in time, while AMG-CG's iterations grow slowly, so
from :func:`crossover_dofs` dofs on ``auto`` tries AMG-CG
(:class:`~femnet.solvers.amg.AMGSolver`, the rigid-body modes ``B`` as
near-null space, the same relative residual ``tol``) within
:data:`TRY_AMG_MAXITER` iterations per column, given up from
:data:`STALL_FROM` iterations on where its recent rate predicts more
(:func:`stalls`), and factors where that does not certify
(:class:`TryAMG`: random rods, on which it stalls near 1e-4), and it
takes AMG-CG alone wherever the direct factor's estimated peak memory
(:func:`~femnet.solvers.memory.solver_bytes`) is more than the available
memory.  CHOLMOD factors once for any number of columns, AMG pays per
column, so the crossover grows with the columns: measured in docs/3d.md
("Automatic solver choice") on welded lattices and random rods for 1 and 6
right-hand sides.  The dimension is read from the matrix's dof positions
(``K.coords``, (n, dim)); a matrix without them is taken as 2D.
"""

import numpy as np

from femnet.errors import FemnetError, IllConditionedError
from femnet.solvers.amg import STALL_EVERY, STALL_FROM, AMGSolver, hopeless, predicted_iterations  # noqa: F401
from femnet.solvers.base import TOL, SolveInfo, as_columns, register
from femnet.solvers.direct import DirectSolver
from femnet.solvers.memory import available_bytes, solver_bytes

#: the automatic choice as a solver of :func:`~femnet.solvers.base.make_solver`
AUTO_SOLVER = ("auto", {})
#: 3D dofs from which AMG-CG is faster than CHOLMOD for one right-hand side
#: (welded simple-cubic lattices: between 48k and 83k dofs, docs/3d.md)
AMG_MIN_DOFS_3D = 56000
#: the crossover grows like ``columns ** AMG_COLUMNS_EXPONENT``: 1.05e5 dofs for 6
#: (between 83k and 132k dofs)
AMG_COLUMNS_EXPONENT = 0.35
#: AMG-CG iterations per column ``auto`` allows before it factors instead
#: (welded lattices need 23-54 up to 4e5 dofs; random rods stall near 1e-4: docs/3d.md)
TRY_AMG_MAXITER = 100
#: :class:`TryAMG` predicts the iterations from ``STALL_FROM`` on, and every
#: ``STALL_EVERY`` after (:func:`stalls`; docs/3d.md: at 20 the prediction
#: of welded lattices is their count to +-3, that of random rods 200-220)


def stalls(tol, maxiter=None):
    """``give_up(history)`` for :class:`~femnet.solvers.amg.AMGSolver`: True
    at iteration ``STALL_FROM`` and every ``STALL_EVERY`` after where
    :func:`~femnet.solvers.amg.predicted_iterations` exceeds ``maxiter``
    (default :data:`TRY_AMG_MAXITER`)."""
    cap = TRY_AMG_MAXITER if maxiter is None else maxiter
    return lambda history: hopeless(history, tol, cap)


def crossover_dofs(columns=1):
    """3D dofs from which ``auto`` takes AMG-CG for ``columns`` right-hand sides."""
    return AMG_MIN_DOFS_3D * float(columns) ** AMG_COLUMNS_EXPONENT


def choose(n_dof, dim, columns=1, available=None, iterative=True):
    """What ``auto`` does for a system of ``n_dof`` dofs in ``dim`` dimensions
    solved for ``columns`` right-hand sides, with ``available`` bytes of
    memory (default :func:`~femnet.solvers.memory.available_bytes`; not
    checked where unknown): ``"cholmod"`` (2D; 3D below
    :func:`crossover_dofs`), ``"try-amg"`` (3D from the crossover on, where
    the factor fits: AMG-CG within :data:`TRY_AMG_MAXITER` iterations, else
    CHOLMOD) or ``"amg"`` (3D where the factor does not fit).  ``iterative``
    False: the factor whatever the size (the network is one on which AMG-CG
    was measured not to converge: every joint a ball joint, as random rods,
    docs/3d.md; a factor that does not fit is refused on CHOLMOD's analysis
    before any numeric work, :mod:`femnet.solvers.cholmod`)."""
    if not (isinstance(columns, (int, np.integer)) and columns >= 1):
        raise FemnetError(f"argument columns: expected a positive integer, got {columns!r}")
    if dim != 3 or not iterative:      # rods: the factor, which refuses itself if it does not fit
        return "cholmod"
    avail = available_bytes() if available is None else float(available)
    if avail is not None and solver_bytes(n_dof, "cholmod", dim) > avail:
        return "amg"
    return "try-amg" if n_dof >= crossover_dofs(columns) and iterative else "cholmod"


class TryAMG:
    """AMG-CG within :data:`TRY_AMG_MAXITER` iterations per column, given up
    as soon as it :func:`stalls`; the columns of a solve it does not certify
    are solved again by CHOLMOD (factored once, at the first such solve,
    with the direct options ``direct``).  ``B`` the near-null space, ``tol``
    the relative residual of both.  ``attempt``: None, or the message of the
    AMG-CG attempt that was given up."""

    def __init__(self, K, B, tol, direct):
        self.K, self.tol, self.direct_options = K, tol, direct
        self.amg = AMGSolver(K, B=B, tol=tol, maxiter=TRY_AMG_MAXITER, give_up=stalls(tol))
        self.direct = self.attempt = None

    def solve(self, B):
        """``(X, SolveInfo)`` for ``B`` (n,) or (n, k): AMG-CG column by column;
        from the first column it does not certify on (or gives up on), CHOLMOD for all columns
        (and every later solve)."""
        if self.direct is None:
            B2, vec = as_columns(B, self.K.shape[0])
            X = np.zeros_like(B2)
            infos = []
            try:
                for j in range(B2.shape[1]):
                    X[:, j], info = self.amg.solve(B2[:, j])
                    infos.append(info)
            except IllConditionedError as exc:
                self.attempt = str(exc)
                self.direct = DirectSolver(self.K, backend="cholmod", tol=self.tol, **self.direct_options)
            else:
                info = SolveInfo("amg", np.concatenate([i.residual for i in infos]),
                                 np.concatenate([i.iterations for i in infos]), self.amg.t_factor,
                                 sum(i.t_solve for i in infos), history=[h for i in infos for h in i.history])
                return (X[:, 0] if vec else X), info
        return self.direct.solve(B)


def resolve(K, options):
    """What ``("auto", options)`` is for ``K`` (n, n): ``(choice, direct, amg)``,
    the :func:`choose` result and the options of the direct solver and of AMG-CG.

    ``options``: ``columns`` (right-hand sides expected, default 1; the bulk
    tensor: 6 in 3D), ``available`` (bytes, :func:`choose`), ``iterative``
    (False: no AMG-CG attempt, :func:`choose`), ``B`` (AMG's
    near-null space, (n, 6) or a function returning it, called only if AMG
    is built; None: constants), ``maxiter`` (AMG-CG's iteration cap where
    the factor does not fit), ``tol`` (the relative residual of either); the
    others go to the direct solver.
    """
    direct = dict(options)
    columns, available = direct.pop("columns", 1), direct.pop("available", None)
    iterative = direct.pop("iterative", True)
    B, maxiter = direct.pop("B", None), direct.pop("maxiter", None)
    coords = getattr(K, "coords", None)
    dim = 2 if coords is None else coords.shape[1]
    choice = choose(K.shape[0], dim, columns, available, iterative)
    amg = {"B": B, "tol": direct.get("tol", TOL)}
    if maxiter is not None:
        amg["maxiter"] = maxiter
    return choice, direct, amg


def auto_solver(K, **options):
    """The solver of :func:`resolve`'s choice for ``K``: a
    :class:`~femnet.solvers.direct.DirectSolver` (2D: the same as
    ``("cholmod", options)``), a :class:`TryAMG` or an
    :class:`~femnet.solvers.amg.AMGSolver`."""
    choice, direct, amg = resolve(K, options)
    if choice == "cholmod":
        return DirectSolver(K, backend="cholmod", **direct)
    B = amg.pop("B")
    B = B() if callable(B) else B
    if choice == "try-amg":
        direct.pop("tol", None)
        return TryAMG(K, B, amg["tol"], direct)
    need = solver_bytes(K.shape[0], "cholmod", 3) / 1e9
    return AMGSolver(K, B=B, note=f"; the direct factor, about {need:.3g} GB, does not fit in the "
                                  "memory available", **amg)


register("auto", auto_solver)
