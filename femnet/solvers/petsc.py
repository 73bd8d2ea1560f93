"""The distributed engine: PETSc through petsc4py (optional, ``pip install femnet[petsc]``).

Solver ``("petsc", {"method": "mumps"})``: MUMPS's parallel sparse Cholesky;
``("petsc", {"method": "gamg"})``: CG preconditioned by PETSc's smoothed-
aggregation AMG (GAMG) with the rigid-body near-null space ``B``.  Run the
command under MPI (``mpiexec -n 4 femnet solve p.json --engine petsc``):
every rank builds the same matrix (the model is assembled on each), keeps
its block of rows of ``D K D`` (``D = diag(K)^{-1/2}``, the symmetric
scaling of the direct solvers) in a PETSc ``MPIAIJ`` matrix, and the factor
(or the AMG hierarchy) is distributed over the ranks; the solution is
gathered to every rank, so the rest of the command runs unchanged and rank 0
alone writes (:func:`is_root`).  The memory that grows fastest, the factor,
is split over the ranks; the model and the matrix are replicated (they are
O(dofs)).

Every solution is certified as the direct solvers certify theirs: by its
relative residual in the energy norm (:func:`~femnet.solvers.base.energy_residuals`,
one correction solve), refined until it meets ``tol`` (at most
``max_refine`` corrections); a floppy matrix is caught by the random probe
column of :class:`~femnet.solvers.direct.DirectSolver` (its Rayleigh quotient
below ``floppy_tol``).  GAMG-CG is bounded like every iterative solve
(:func:`~femnet.solvers.amg.iteration_bound`) and ends with one line where
it does not reach ``tol``.
"""

import time

import numpy as np
import scipy.sparse as sp

from femnet.errors import FemnetError, FloppyNetworkError, IllConditionedError
from femnet.solvers.amg import iteration_bound
from femnet.solvers.base import TOL, SolveInfo, as_columns, energy_residuals, register
from femnet.solvers.direct import FLOPPY_TOL, scaled_triplets

METHODS = ("mumps", "gamg")
#: how to install the engine (named in the error where petsc4py is missing)
INSTALL = ("the PETSc engine needs petsc4py, built against an installed PETSc of its version "
           "(e.g. Debian's petsc-dev and petsc4py 3.18.5: docs/3d.md, \"Beyond one machine\")")


#: the command lines' ``--engine``: femnet's own solvers, or PETSc's MUMPS or GAMG-CG
ENGINES = ("femnet", "petsc", "petsc-gamg")


def engine_solver(engine, solver):
    """The solver of ``--engine engine``: ``solver`` itself for ``femnet``, else
    ``("petsc", {"method": ...})`` (petsc4py checked here, before any work)."""
    if engine not in ENGINES:
        raise FemnetError(f"argument engine: expected one of {', '.join(ENGINES)}, got {engine!r}")
    if engine == "femnet":
        return solver
    petsc()
    return "petsc", {"method": "gamg" if engine == "petsc-gamg" else "mumps"}


def petsc():
    """petsc4py's ``PETSc`` module, initialised without reading the command line."""
    import sys
    try:
        import petsc4py
    except ImportError:
        raise FemnetError(INSTALL) from None
    if "petsc4py.PETSc" not in sys.modules:
        petsc4py.init([])                          # PETSc options from the environment only
    from petsc4py import PETSc
    return PETSc


def is_root():
    """True on MPI rank 0, and wherever petsc4py is absent or MPI was not started."""
    import importlib.util
    import sys
    if "petsc4py.PETSc" not in sys.modules or importlib.util.find_spec("petsc4py") is None:
        return True
    from petsc4py import PETSc
    return PETSc.COMM_WORLD.getRank() == 0


def ranks():
    """The number of MPI ranks of PETSc's world (1 without MPI)."""
    return petsc().COMM_WORLD.getSize()


class PetscSolver:
    """``K X = B`` by PETSc (module docstring): ``method`` ``mumps`` (direct)
    or ``gamg`` (CG with ``B`` the near-null space, (n, k), None: none);
    ``tol`` the energy-norm residual every column must reach; ``maxiter``
    GAMG-CG's cap (default :func:`~femnet.solvers.amg.iteration_bound`)."""

    def __init__(self, K, method="mumps", tol=TOL, max_refine=4, check_floppy=True,
                 floppy_tol=FLOPPY_TOL, B=None, maxiter=None, ordering=None):
        if method not in METHODS:
            raise FemnetError(f"argument method: expected one of {METHODS}, got {method!r}")
        PETSc = petsc()
        t0 = time.perf_counter()
        self.K = K
        self.n = n = K.shape[0]
        self.method, self.tol, self.max_refine = method, tol, max_refine
        self.check_floppy, self.floppy_tol = check_floppy, floppy_tol
        diag = K.diagonal()
        if np.any(diag <= 0):
            raise FloppyNetworkError(f"{int(np.sum(diag <= 0))} degrees of freedom have no stiffness")
        self.d = d = 1.0 / np.sqrt(diag)
        comm = PETSc.COMM_WORLD
        rank, size = comm.getRank(), comm.getSize()
        counts = [n // size + (q < n % size) for q in range(size)]
        self.start, self.nloc = int(sum(counts[:rank])), counts[rank]
        r, c, v = scaled_triplets(K, d, lower=False)
        mine = (r >= self.start) & (r < self.start + self.nloc)
        S = sp.csr_matrix((v[mine], (r[mine] - self.start, c[mine])), shape=(self.nloc, n))
        S.sum_duplicates()
        del r, c, v, mine
        A = PETSc.Mat().createAIJ(size=((self.nloc, n), (self.nloc, n)), comm=comm,
                                  csr=(S.indptr.astype(PETSc.IntType), S.indices.astype(PETSc.IntType),
                                       S.data))
        A.setOption(PETSc.Mat.Option.SPD, True)
        A.assemble()
        ksp = PETSc.KSP().create(comm)
        ksp.setOperators(A)
        pc = ksp.getPC()
        if method == "mumps":
            ksp.setType("preonly")
            pc.setType("cholesky")
            pc.setFactorSolverType("mumps")
        else:
            self.maxiter = iteration_bound(n) if maxiter is None else int(maxiter)
            ksp.setType("cg")
            pc.setType("gamg")
            if B is not None:                          # modes of the scaled matrix, orthonormal
                Q = np.linalg.qr(np.asarray(B, dtype=float) / d[:, None])[0]
                vecs = []
                for j in range(Q.shape[1]):
                    w = A.createVecRight()
                    w.setArray(Q[self.start:self.start + self.nloc, j])
                    vecs.append(w)
                A.setNearNullSpace(PETSc.NullSpace().create(vectors=vecs, comm=comm))
            # relative to |b| of the scaled system; the energy norm is certified below
            ksp.setTolerances(rtol=0.1 * tol, atol=0.0, max_it=self.maxiter)
        ksp.setFromOptions()
        ksp.setUp()                                    # the factorization / the hierarchy
        self.A, self.ksp, self._PETSc = A, ksp, PETSc
        self._b, self._x = A.createVecLeft(), A.createVecRight()
        self._gather, self._all = PETSc.Scatter.toAll(self._x)
        self.t_factor = time.perf_counter() - t0

    def _solve_scaled(self, Y):
        """``(D K D)^{-1} Y`` column by column, every rank given the whole of ``Y`` (n, k)."""
        out = np.empty_like(Y)
        its = []
        for j in range(Y.shape[1]):                   # columns: a handful of load cases
            self._b.setArray(Y[self.start:self.start + self.nloc, j])
            self.ksp.solve(self._b, self._x)
            if self.method == "gamg":
                its.append(self.ksp.getIterationNumber())
                if self.ksp.getConvergedReason() < 0:
                    raise IllConditionedError(
                        f"PETSc GAMG-CG stopped after {self.ksp.getIterationNumber()} iterations at "
                        f"relative residual {self.ksp.getResidualNorm() / max(np.linalg.norm(Y[:, j]), 1e-300):.1e} "
                        f"(target {self.tol:.0e}, bound {self.maxiter}; reason "
                        f"{self.ksp.getConvergedReason()})")
            self._gather.scatter(self._x, self._all)
            out[:, j] = self._all.getArray()
        return out, its

    def solve(self, B):
        """Solve ``K X = B``; ``B`` (n,) or (n, k).  Returns ``(X, SolveInfo)``."""
        t0 = time.perf_counter()
        B2, vec = as_columns(B, self.n)
        k = B2.shape[1]
        d = self.d[:, None]
        rhs = B2 * d
        min_eig = np.nan
        if self.check_floppy:
            z = np.random.default_rng(12345).standard_normal(self.n)
            rhs = np.column_stack([rhs, z])
        Y, its = self._solve_scaled(rhs)
        if self.check_floppy:
            y = Y[:, -1]
            min_eig = float(z @ y / (y @ y))
            if not np.isfinite(min_eig) or min_eig < self.floppy_tol:
                raise FloppyNetworkError(
                    f"stiffness matrix is numerically singular (smallest scaled eigenvalue "
                    f"<= {min_eig:.1e}): a floppy sub-network")
            Y = Y[:, :k]
        X = Y * d
        res = np.zeros(k)
        corrections = 0
        for _ in range(self.max_refine + 1):
            Rs = (B2 - self.K @ X) * d
            C, more = self._solve_scaled(Rs)
            its += more
            res = energy_residuals(B2, X, R=Rs, dX=C)
            X = X + C * d
            corrections += 1
            if np.all(res <= self.tol):
                break
        info = SolveInfo(f"petsc-{self.method}", res, np.full(k, corrections + (max(its) if its else 0)),
                         self.t_factor, time.perf_counter() - t0, corrections, min_eig)
        if not (np.all(res <= self.tol) and np.all(np.isfinite(X))):
            raise IllConditionedError(f"PETSc {self.method} solve reached relative residual "
                                      f"{np.max(res):.1e} > {self.tol:.0e} after {corrections} "
                                      "refinements: ill-conditioned network")
        return (X[:, 0] if vec else X), info


register("petsc", PetscSolver)
