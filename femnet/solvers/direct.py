"""Sparse direct solvers with symmetric scaling, refinement and checks.

The matrix is scaled symmetrically, ``D K D`` with ``D = diag(K)^{-1/2}``, so
that ultra-stiff short segments and ultra-soft bending modes share one scale
(pivots are then O(1) for a healthy network).  Every solution is certified
by its relative residual in the energy norm
(:func:`~femnet.solvers.base.energy_residuals`): with cvxopt's CHOLMOD that
costs half a solve (the forward substitution of the residual); columns above
``tol`` are corrected by iterative refinement and certified again.  Other
backends refine once to get the same measure.
A floppy mode (zero-energy mechanism that pruning cannot see) is detected by
one inverse-iteration step on a fixed random vector solved together with the
loads: its Rayleigh quotient bounds the smallest eigenvalue of ``D K D`` from
above.  Below :data:`FLOPPY_TOL` the probe's mode is weighed again by
:func:`mode_quotient`, its Rayleigh quotient summed from the element
deformations: a mechanism (rounding-small, below :data:`MECHANISM_TOL`) is
refused as floppy, a rigid structure whose conditioning is beyond double
precision (a cantilever of 5000 equal segments) as ill-conditioned.  Both
measures are invariant under uniform scalings of lengths, moduli and loads.

CHOLMOD factors in a fill-reducing order: its own AMD, or AMD or nested
dissection of the node graph (:mod:`femnet.solvers.ordering`) when the
matrix carries the dofs' node positions (``ElementSystem.coords``);
``ordering="auto"`` picks by size.  CHOLMOD is called directly (:mod:`femnet.solvers.cholmod`):
the lower triangle of ``D K D`` comes straight from the element factors with
the scaling folded in (:meth:`~femnet.frame.assembly.ElementSystem.triplets`,
32-bit indices), scipy sums the duplicates into compressed columns (the one
sort) and renumbers them into the nested-dissection order, and CHOLMOD
factors that matrix in place, while METIS runs in a thread beside the
assembly (:func:`_lean_factor`).  Where that binding is unavailable,
cvxopt's ``cholmod`` interface gives the same results with more memory.
"""

import time

import numpy as np
import scipy.sparse as sp

from femnet.errors import FloppyNetworkError, IllConditionedError
from femnet.solvers.base import TOL, SolveInfo, as_columns, energy_residuals, register
from femnet.solvers.memory import release_freed_memory
from femnet.solvers.ordering import (AUTO_MIN_DOFS, dof_permutation, node_amd_available, node_amd_of_nodes,
                                     ordering_permutation, resolve_ordering)
from femnet.timing import stage

#: smallest eigenvalue of D K D below which a network counts as floppy
FLOPPY_TOL = 1e-14
#: below FLOPPY_TOL, the Rayleigh quotient of the softest mode (evaluated
#: accurately, :func:`mode_quotient`) that tells a mechanism (below) from a
#: stiff structure whose conditioning is beyond double precision (above)
MECHANISM_TOL = 1e-24


def mode_quotient(K, x):
    r"""Rayleigh quotient of ``x`` in the solver's scaled metric,
    :math:`x^T K x / \sum_i K_{ii} x_i^2` (that of ``y = D^{-1} x`` for ``D K D``),
    for an element system whose factors are all non-negative (positive
    semidefinite by construction; NaN for any other matrix: an indefinite
    tangent's softest mode is no question of conditioning).

    It is summed from the element factors, :math:`\sum_e \sum_r k_r (F_r
    \cdot x_e)^2`: a sum of squares of each element's own deformation,
    accurate to rounding of each term, so it is ``eps^2``-small for a
    mechanism (every element moves rigidly) and, by the Courant-Fischer
    theorem, at least the smallest eigenvalue of ``D K D`` for any ``x``: a
    stiff structure whose softest mode is beyond double precision is not
    mistaken for a mechanism.  Cost O(n): only failing solves call it.
    """
    x = np.asarray(x, dtype=float)
    scale = np.abs(x).max(initial=0.0)
    if not (hasattr(K, "F") and np.all(K.k >= 0) and np.isfinite(scale) and scale > 0):
        return np.nan
    x = x / scale
    with np.errstate(all="ignore"):
        q = np.einsum("eri,ei->er", K.F, K.gather(x[:, None])[:, :, 0])
        return float(np.sum(K.k * q * q)) / float(np.sum(K.diagonal() * x * x))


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
    ordering : ``auto`` (default) | ``amd`` | ``node-amd`` | ``nd`` | ``cheaper``
        fill-reducing ordering of the CHOLMOD factor (``cheaper``: AMD or
        ``nd``, whichever CHOLMOD's analysis gives fewer flops, the 3D
        ``auto`` of large systems; other backends use
        their own); ``node-amd`` and ``nd`` need ``K.coords`` and fall back to ``amd``
        without them (:func:`~femnet.solvers.ordering.resolve_ordering`).
        The ordering used is reported in ``SolveInfo.ordering``.
    reuse : DirectSolver, optional
        an earlier solver of a matrix with the same pattern (Newton's
        tangents): its CHOLMOD analysis is reused and its factor overwritten
        with this matrix's (the earlier solver must not be used again); a
        pattern that differs is analysed afresh.
    refactorable : bool
        keep the pattern of the factored matrix so that a later solver can
        ``reuse`` this one (costs a copy of the pattern; CHOLMOD binding only).
    """

    def __init__(self, K, backend="cholmod", tol=TOL, max_refine=4, check_floppy=True,
                 floppy_tol=FLOPPY_TOL, ordering="auto", reuse=None, refactorable=False):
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
        coords = getattr(K, "coords", None)
        if not hasattr(self.K, "coords"):
            self.K.coords = coords                 # a scipy copy of K keeps the dofs' positions
        self.ordering = resolve_ordering(ordering, self.n, coords)
        if backend != "cholmod":
            self.ordering = ""                     # the backend's own ordering
        lean = _lean_library(self.n, self.K) if backend == "cholmod" else None
        if self.ordering == "cheaper" and lean is None:
            self.ordering = "amd"                   # cvxopt's interface: no analysis to compare
        self.cholmod_factor = None                  # femnet.solvers.cholmod.Factor where used
        try:
            # None where the factor outgrows 32-bit indices: cvxopt's 64-bit path below
            old = getattr(reuse, "cholmod_factor", None)
            F = self.cholmod_factor = lean and _lean_factor(lean, self.K, self.d, self.ordering, old,
                                                             refactorable)
            if F is not None:
                self._solve, self._forward = (lambda B: F.solve(B, overwrite=True)), F.forward
                if self.ordering == "cheaper":
                    self.ordering = "amd" if F.ordering == "amd" else "nd"
            elif backend == "cholmod":
                perm = None
                self.ordering = "amd" if self.ordering == "cheaper" else self.ordering
                if self.ordering in NODE_ORDERINGS:
                    with stage("ordering"):
                        perm = ordering_permutation(self.ordering, coords, *coupled_dofs(self.K))
                self._solve, self._forward = _cvxopt(cholmod_matrix(self.K, self.d), perm)
            else:
                trip = scaled_triplets(self.K, self.d, lower=False)
                self._solve, self._forward = _BACKENDS[backend](*trip, self.n), None
        except _NotPD as exc:
            raise FloppyNetworkError(f"stiffness matrix not positive definite ({exc}): floppy network") from None
        self.t_factor = time.perf_counter() - t0

    def solve(self, B):
        """Solve ``K X = B``; ``B`` (n,) or (n, k).  Returns ``(X, SolveInfo)``."""
        t0 = time.perf_counter()
        B2, vec = as_columns(B, self.n)
        k = B2.shape[1]
        d = self.d[:, None]
        # Fortran order end to end: CHOLMOD reads and writes columns (no transposed copies)
        rhs = np.empty((self.n, k + int(self.check_floppy)), order="F")
        np.multiply(B2, d, out=rhs[:, :k])
        nb = np.linalg.norm(rhs[:, :k], axis=0)
        nb[nb == 0] = 1.0
        if self.check_floppy:
            z = np.random.default_rng(12345).standard_normal(self.n)
            rhs[:, k] = z
        Y = self._solve(rhs)
        del rhs
        min_eig = np.nan
        if self.check_floppy:
            y = Y[:, -1]
            min_eig = float(z @ y / (y @ y))
            if not np.isfinite(min_eig) or min_eig < self.floppy_tol:
                rho = mode_quotient(self.K, y * self.d)
                if rho >= MECHANISM_TOL:
                    raise IllConditionedError(beyond_double(rho))
                raise FloppyNetworkError(
                    f"stiffness matrix is numerically singular (smallest scaled eigenvalue "
                    f"<= {min_eig:.1e}): a floppy sub-network, or ultra-short segments "
                    "(raise min_segment)")
        X = Y[:, :k]
        X *= d
        # refinement: each pass forms r = b - K x and certifies x by its
        # energy-norm residual r^T K^-1 r (see energy_residuals).  With the
        # factor's forward solve that is |L^-1 P D r|^2, half a solve; columns
        # above tol are then corrected by x += K^-1 r and checked again.
        # Without it the correction K^-1 r itself gives r^T K^-1 r and is added.
        # Residuals are formed in double precision first; if that stalls above
        # tol (its rounding floor is ~eps*cond), in extended precision
        # (mixed-precision refinement), which reaches the double-precision floor.
        res, res_l2, its = np.zeros(k), np.zeros(k), np.zeros(k, np.int64)
        todo = np.arange(k)
        steps = corrections = 0                      # certificate passes, correction solves
        while len(todo):
            every = len(todo) == k                    # no column copies on the first pass
            Xt, Bt = (X, B2) if every else (X[:, todo], B2[:, todo])
            if steps > self.max_refine:
                Rs = _extended_residual(self.K, Xt, Bt)
            else:
                Rs = self.K @ Xt
                np.subtract(Bt, Rs, out=Rs)
            Rs *= d                                   # D r: the residual of the scaled system
            res_l2[todo] = np.linalg.norm(Rs, axis=0) / nb[todo]     # see residuals()
            its[todo] += 1
            steps += 1
            if self._forward is not None:
                res[todo] = energy_residuals(Bt, Xt, W=self._forward(Rs))
                bad = res[todo] > self.tol
                if np.any(bad):
                    corrections += 1
                    C = self._solve(Rs if np.all(bad) else Rs[:, bad])
                    C *= d
                    X[:, todo[bad]] += C
            else:
                corrections += 1
                C = self._solve(Rs)                   # D^-1 K^-1 r: r^T K^-1 r = (D r).C
                res[todo] = energy_residuals(Bt, Xt, R=Rs, dX=C)
                C *= d
                X[:, todo] = Xt + C
                bad = res[todo] > self.tol
            todo = todo[bad]
            if steps > 2 * self.max_refine + 1:
                break
        info = SolveInfo(self.backend, res, its, self.t_factor,
                         time.perf_counter() - t0, corrections, min_eig, residual_l2=res_l2,
                         ordering=self.ordering)
        if not (np.all(res <= self.tol) and np.all(np.isfinite(X))):     # NaN fails too
            if not (np.all(np.isfinite(res)) and np.all(np.isfinite(X))):
                raise IllConditionedError("the solution overflows double precision (not finite): "
                                          "loads too large for this stiffness; the problem is "
                                          "linear: scale them down")
            raise IllConditionedError(
                f"direct solve reached relative residual {np.max(res):.1e} > {self.tol:.0e} "
                f"after {corrections} refinements: ill-conditioned network")
        return (X[:, 0] if vec else X), info


def beyond_double(rho):
    """The refusal of a stiff structure whose softest mode, of scaled stiffness
    ``rho`` (:func:`mode_quotient`), is beyond double precision."""
    return (f"ill-conditioned beyond double precision: the structure is rigid (its softest mode "
            f"stores energy: not a mechanism) but its condition number, about {1 / rho:.0e}, "
            f"exceeds the {1 / FLOPPY_TOL:.0e} a solve certified to {TOL:.0e} can have; e.g. very "
            "many short segments in series, or stiffnesses of very different sizes")


class _NotPD(Exception):
    pass


#: shift of the scaled matrix and inverse-iteration steps of :func:`singular_mode_quotient`
SINGULAR_SHIFT, SINGULAR_STEPS = 1e-14, 4


def singular_mode_quotient(K):
    """:func:`mode_quotient` of the softest mode of an element system whose
    ``D K D`` Cholesky could not factor: inverse iteration with ``D K D +
    SINGULAR_SHIFT I`` (:func:`shifted_solver`, a factorization of its own:
    for diagnosis after a failure only) on the probe's random start.  NaN where even the
    shifted matrix cannot be factored, or the matrix is not an element system
    with non-negative factors."""
    diag = K.diagonal() if hasattr(K, "F") else None
    if diag is None or not (np.all(K.k >= 0) and np.all(diag > 0)):
        return np.nan
    n = K.shape[0]
    d = 1.0 / np.sqrt(diag)
    r, c, v = scaled_triplets(K, d, lower=False)
    idx = np.arange(n)
    try:
        solve = shifted_solver(np.concatenate([r, idx]), np.concatenate([c, idx]),
                               np.concatenate([v, np.full(n, SINGULAR_SHIFT)]), n)
    except FloppyNetworkError:
        return np.nan
    y = np.random.default_rng(12345).standard_normal(n)
    for _ in range(SINGULAR_STEPS):
        y = solve(y)
        y /= np.linalg.norm(y)
    return mode_quotient(K, y * d)


def shifted_solver(rows, cols, vals, n):
    """A solve with the symmetric matrix of full COO triplets (duplicates summed)
    for diagnosis of a singular system shifted to be just definite: CHOLMOD
    where it loads and the shifted matrix factors (measured on a floppy 3D
    problem of 4e4 dofs: SuperLU's factor took 14 s), else SuperLU without
    pivoting, which does not stop at a pivot rounded below zero; raises
    :class:`FloppyNetworkError` where that too breaks down."""
    from femnet.solvers.cholmod import FactorError, library
    lib = library() if max(n, len(vals)) < 2**31 - 1 else None
    if lib is not None:
        lower = rows >= cols
        S = sp.csc_matrix((vals[lower], (rows[lower], cols[lower])), shape=(n, n))
        S.indices, S.indptr = S.indices.astype(np.int32, copy=False), S.indptr.astype(np.int32, copy=False)
        try:
            F = lib.factor(S)
            return lambda b: F.solve(b[:, None])[:, 0]
        except FactorError:
            pass                                  # not definite in rounding (or too large): LU
    try:
        return _superlu(rows, cols, vals, n)
    except _NotPD as exc:
        raise FloppyNetworkError(f"stiffness matrix not positive definite ({exc}): floppy network") from None


def _extended_residual(K, X, B):
    """``B - K X`` computed in ``np.longdouble``, rounded to double."""
    if hasattr(K, "matvec_extended"):
        KX = K.matvec_extended(X)
    else:
        KX = K.astype(np.longdouble) @ X.astype(np.longdouble)
    return np.asarray(B.astype(np.longdouble) - KX, dtype=float)


def scaled_triplets(K, d, lower):
    """COO triplets of ``D K D`` (``D = diag(d)``) of an element system or a
    scipy matrix; duplicates allowed, ``lower``: the lower triangle only."""
    if hasattr(K, "triplets"):
        if lower:
            return K.triplets(lower=True, scale=d)
        r, c, v = K.triplets()
    else:
        C = K.tocoo()
        keep = C.row >= C.col if lower else slice(None)
        r, c, v = C.row[keep], C.col[keep], C.data[keep]
    return r, c, v * d[r] * d[c]


def coupled_dofs(K):
    """Dof pairs that span the matrix graph, for the ordering: one per element
    (a free dof of each end: every dof of an end sits at one node) for an
    element system, the matrix pattern otherwise."""
    if hasattr(K, "edofs"):
        w = K.edofs.shape[1] // 2                   # dofs per end: 3 in 2D, 6 in 3D
        a, b = K.edofs[:, :w].max(axis=1), K.edofs[:, w:].max(axis=1)
        ok = (a >= 0) & (b >= 0)
        return a[ok], b[ok]
    C = K.tocoo()
    return C.row, C.col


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


#: orderings computed from the node graph (``K.coords``), as a dof permutation
NODE_ORDERINGS = ("node-amd", "nd")
#: from this many dofs on, METIS runs in a thread while the matrix is built
OVERLAP_MIN_DOFS = 20000
#: below this many dofs CHOLMOD postorders the nested-dissection order: bigger
#: supernodes, R = L numeric 5.0 -> 3.6 ms; above it the order is factored as
#: it is, because the postorder's amalgamation grows the factor (R = 10 L:
#: 56.8 M -> 64.1 M entries, +58 MB) for no net time (numeric -0.13 s, analysis +0.13 s)
POSTORDER_MAX_DOFS = 100000


def _lean_library(n, K):
    """femnet's own CHOLMOD binding (:mod:`femnet.solvers.cholmod`) where it
    loads and the system fits its 32-bit indices, else None (cvxopt's)."""
    from femnet.solvers.cholmod import library
    m = K.n_lower_triplets() if hasattr(K, "n_lower_triplets") else K.nnz
    return library() if max(n, m) < 2**31 - 1 else None


def _lean_factor(lib, K, d, ordering, old=None, refactorable=False):
    """Factor ``D K D`` with femnet's CHOLMOD binding; its
    :class:`~femnet.solvers.cholmod.Factor`, or None where CHOLMOD reports
    the factor too large for 32-bit indices.  ``old``: a factor of the same
    ordering kind and pattern, refactored in place (no ordering, no analysis)
    where the pattern matches; ``refactorable``: the new factor keeps its
    pattern for that.

    scipy sums the lower-triangle triplets of ``D K D`` into compressed
    columns.  With ``nd`` the dofs are ordered by :func:`dof_permutation`,
    in a thread from :data:`OVERLAP_MIN_DOFS` dofs on (METIS runs without
    the GIL) while the matrix is summed and the element system prepares its
    product (:meth:`~femnet.frame.assembly.ElementSystem.prepare_product`);
    the summed entries are then renumbered into ``S = tril(P D K D P^T)``,
    which CHOLMOD factors in place (below :data:`POSTORDER_MAX_DOFS` in
    the order after CHOLMOD's postorder of ``P``).  With ``node-amd`` the
    order comes first and the matrix is built in it (:func:`_node_amd_factor`).
    With ``amd`` CHOLMOD orders ``tril(D K D)`` itself.
    """
    from concurrent.futures import ThreadPoolExecutor

    n = K.shape[0]
    if old is not None and ordering != "cheaper" and old.n == n \
            and (old.ordering == "amd") == (ordering not in NODE_ORDERINGS):
        F = _refactor(old, K, d)
        if F is not None:
            return F

    if ordering == "node-amd":
        return _node_amd_factor(lib, K, d, refactorable)

    def order():
        with stage("metis"):                      # METIS's own time; "ordering" is the wait for it
            return dof_permutation(K.coords, *coupled_dofs(K))
    job = None
    if ordering in ("nd", "cheaper") and n >= OVERLAP_MIN_DOFS:
        pool = ThreadPoolExecutor(max_workers=1)
        job = pool.submit(order)
        pool.shutdown(wait=False)                 # returns at once; the job runs on
    with stage("triplets"):
        if hasattr(K, "n_lower_triplets"):
            m = K.n_lower_triplets()
            r, c, v = np.empty(m, np.int32), np.empty(m, np.int32), np.empty(m)
            K.triplets(lower=True, scale=d, out=(r, c, v))
        else:
            r, c, v = scaled_triplets(K, d, lower=True)
            r, c = r.astype(np.int32), c.astype(np.int32)
    with stage("matrix"):
        S = sp.csc_matrix((v, (r, c)), shape=(n, n))          # sums the duplicates
    del r, c, v
    perm = permute = None
    if ordering == "cheaper":
        return _cheaper_factor(lib, S, (order() if job is None else job.result()).astype(np.int32),
                               refactorable)
    if ordering == "nd":
        if job is not None and hasattr(K, "prepare_product"):
            K.prepare_product()                   # needed by the residuals; now, while METIS runs
        with stage("ordering"):
            perm = (order() if job is None else job.result()).astype(np.int32)
        if n < POSTORDER_MAX_DOFS:
            S_nat = S
            permute = lambda q: _permuted_lower(S_nat, q)     # noqa: E731
        else:
            with stage("matrix"):
                S = _permuted_lower(S, perm)
    release_freed_memory(8 * S.nnz)                 # METIS's, the triplets' and the first S's heap
    return _factor_or_raise(lib, S, perm, permute, refactorable)


def _cheaper_factor(lib, S, perm, refactorable=False):
    """The factor of ``S = tril(D K D)`` in CHOLMOD's AMD or in the nested
    dissection ``perm``, whichever CHOLMOD's symbolic analysis gives fewer
    flops."""
    with stage("matrix"):
        Sp = _permuted_lower(S, perm)
    from femnet.solvers.cholmod import TOO_LARGE, FactorError

    def flops(M, natural):
        try:
            return lib.analyze(M, natural)[0]
        except FactorError as exc:          # a factor beyond 32-bit indices: not this order
            if exc.status != TOO_LARGE:
                raise
            return np.inf
    with stage("symbolic"):
        amd, nd = flops(S, False), flops(Sp, True)
    if nd <= amd:
        del S
        release_freed_memory(8 * Sp.nnz)
        return _factor_or_raise(lib, Sp, perm, None, refactorable)
    del Sp
    release_freed_memory(8 * S.nnz)
    return _factor_or_raise(lib, S, None, None, refactorable)


def _factor_or_raise(lib, S, perm=None, permute=None, refactorable=False):
    """``lib.factor(...)`` with CHOLMOD's refusals as the solver's: not positive
    definite, :class:`_NotPD`; too large for 32-bit indices, None; out of
    memory, MemoryError; more than the available memory by the analysis, FemnetError."""
    from femnet.errors import FemnetError
    from femnet.solvers.cholmod import EXCEEDS_MEMORY, NOT_POSDEF, OUT_OF_MEMORY, TOO_LARGE, FactorError
    try:
        return lib.factor(S, perm, permute, keep_pattern=refactorable)
    except FactorError as exc:
        if exc.status == NOT_POSDEF:
            raise _NotPD(str(exc)) from None
        if exc.status == EXCEEDS_MEMORY:            # refused before the numeric work
            raise FemnetError(f"{exc}: a smaller problem, or the PETSc engine on several "
                              "machines (docs/3d.md)") from None
        if exc.status == TOO_LARGE:               # the factor outgrew 32-bit indices
            return None
        raise MemoryError(f"CHOLMOD: {exc}") if exc.status == OUT_OF_MEMORY else RuntimeError(f"CHOLMOD: {exc}")


def _node_amd_factor(lib, K, d, refactorable=False):
    """The ``node-amd`` factor: the order first (AMD of the node graph, ~1 ms
    at R = L), then the lower triangle of ``D K D`` built straight in that
    order (:meth:`~femnet.frame.assembly.ElementSystem.triplets` with
    ``numbering``), summed into compressed columns once and factored in
    place, without CHOLMOD's postorder (AMD's order is postordered already:
    the same supernodes, measured at R = L)."""
    n = K.shape[0]
    with stage("ordering"):
        perm = ordering_permutation("node-amd", K.coords, *coupled_dofs(K)).astype(np.int32)
        rank = np.empty(n, np.int32)
        rank[perm] = np.arange(n, dtype=np.int32)
    with stage("triplets"):
        if hasattr(K, "n_lower_triplets"):
            m = K.n_lower_triplets()
            r, c, v = np.empty(m, np.int32), np.empty(m, np.int32), np.empty(m)
            K.triplets(lower=True, scale=d, out=(r, c, v), numbering=rank)
        else:
            r, c, v = scaled_triplets(K, d, lower=True)
            r, c = rank[r], rank[c]
            r, c = np.maximum(r, c), np.minimum(r, c)
    with stage("matrix"):
        S = sp.csc_matrix((v, (r, c)), shape=(n, n))          # sums the duplicates
        S.indices, S.indptr = S.indices.astype(np.int32, copy=False), S.indptr.astype(np.int32, copy=False)
    del r, c, v
    release_freed_memory(8 * S.nnz)
    return _factor_or_raise(lib, S, perm, None, refactorable)


def _refactor(F, K, d):
    """``F`` refactored with ``D K D`` where its pattern is the one ``F`` was
    built from, else None."""
    from femnet.solvers.cholmod import NOT_POSDEF, FactorError
    r, c, v = scaled_triplets(K, d, lower=True)
    with stage("matrix"):
        S = sp.csc_matrix((v, (r.astype(np.int32), c.astype(np.int32))), shape=K.shape)
        if F.ordering != "amd":
            S = _permuted_lower(S, F.perm)
        S.indices, S.indptr = S.indices.astype(np.int32, copy=False), S.indptr.astype(np.int32, copy=False)
    if not F.keeps_pattern or not F.same_pattern(S):
        return None
    try:
        F.refactor(S)
    except FactorError as exc:
        if exc.status == NOT_POSDEF:
            raise _NotPD(str(exc)) from None
        raise RuntimeError(f"CHOLMOD: {exc}") from None
    return F


class PatternFactor:
    """Repeated CHOLMOD factors of ``K + diag(shift)`` for element systems ``K`` of
    one dof pattern (Newton's tangents, full, clipped or shifted), without the
    checks of :class:`DirectSolver` (no floppy probe, no refinement: the caller
    tests what it gets).

    The compressed columns of ``tril(D (K + diag(shift)) D)``, ``D = diag(K +
    shift)^(-1/2)``, are laid out once from the element dofs (``K.edofs``,
    the diagonal always present): each matrix only sums its block entries
    (:meth:`~femnet.frame.assembly.ElementSystem.upper_entries`) into that
    layout (one ``bincount``), the shift is added to the diagonal, the
    entries are scaled, and the matrix is refactored on the first factor's analysis (:meth:`femnet.solvers.cholmod.Factor.refactor`; AMD
    order, as :class:`DirectSolver` orders a matrix without coordinates).
    Built by :func:`pattern_factor`.
    """

    def __init__(self, lib, K):
        self.lib, self.n = lib, K.shape[0]
        p, q = np.triu_indices(K.edofs.shape[1])
        # the order: AMD of the node graph from AUTO_MIN_DOFS dofs on (the nodes read off
        # the element ends), else CHOLMOD's AMD of the dof graph
        self.perm = end_node_amd(K) if self.n >= AUTO_MIN_DOFS and node_amd_available() else None
        self.rank = None if self.perm is None else np.argsort(self.perm)       # dof -> position
        rank = np.arange(self.n) if self.rank is None else self.rank
        a, b = rank[K.edofs[:, p].ravel()], rank[K.edofs[:, q].ravel()]
        free = np.minimum(K.edofs[:, p], K.edofs[:, q]).ravel() >= 0
        idx = np.arange(self.n)
        # (col, row) of the lower triangle, column-major: the CSC order; the diagonal always
        key = np.concatenate([np.minimum(a, b)[free].astype(np.int64) * self.n + np.maximum(a, b)[free],
                              idx * (self.n + 1)])
        uniq, inv = np.unique(key, return_inverse=True)
        # the data position of every element entry; entries of fixed dofs go to a dump slot
        self.pos = np.full(len(a), len(uniq), np.int64)
        self.pos[free] = inv[:int(free.sum())]
        self.diag = inv[int(free.sum()):]             # in the order's numbering
        self.indices, self.cols = (uniq % self.n).astype(np.int32), (uniq // self.n).astype(np.int32)
        self.indptr = np.searchsorted(self.cols, np.arange(self.n + 1)).astype(np.int32)
        self.factor = None

    def solver(self, K, shift):
        """``b -> (K + diag(shift))^{-1} b`` (n,) for the element system ``K`` of this
        pattern; :class:`~femnet.errors.FloppyNetworkError` where it is not positive
        definite.  The factor of the previous call is overwritten (its solver must
        not be used again)."""
        from femnet.solvers.cholmod import NOT_POSDEF, FactorError
        with stage("triplets"):
            data = np.bincount(self.pos, K.upper_entries().ravel(), minlength=len(self.indices) + 1)[:-1]
            data[self.diag] += shift if self.perm is None else shift[self.perm]
            diag = data[self.diag]
            if np.any(diag <= 0):
                raise FloppyNetworkError(f"{int(np.sum(diag <= 0))} degrees of freedom have no stiffness")
            dp = 1.0 / np.sqrt(diag)                        # in the order's numbering
            data *= dp[self.indices]
            data *= dp[self.cols]
            d = dp if self.rank is None else dp[self.rank]
        S = sp.csc_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))
        S.indices, S.indptr = self.indices, self.indptr          # scipy may widen them
        S.has_sorted_indices = True
        try:
            if self.factor is None:
                self.factor = _factor_or_raise(self.lib, S, self.perm, refactorable=True)
                if self.factor is None:
                    raise MemoryError("CHOLMOD: the tangent's factor outgrows 32-bit indices")
            else:
                try:
                    self.factor.refactor(S)
                except FactorError as exc:
                    if exc.status == NOT_POSDEF:
                        raise _NotPD(str(exc)) from None
                    raise RuntimeError(f"CHOLMOD: {exc}") from None
        except _NotPD as exc:
            raise FloppyNetworkError(f"stiffness matrix not positive definite ({exc})") from None
        F = self.factor

        def solve(b):
            y = F.solve((np.asarray(b, dtype=float) * d)[:, None], overwrite=True)[:, 0]
            y *= d
            return y
        return solve


def end_node_amd(K):
    """Node-graph AMD permutation of the dofs of the element system ``K`` whose
    dof positions are not known (:func:`~femnet.solvers.ordering.node_amd_of_nodes`):
    the free dofs of one element end sit at one node, which every element that
    shares it sees with the same free dofs (a rotational spring's ends, one
    rotation each, lie in nodes the other elements define), numbered here by
    its smallest dof."""
    n, w = K.shape[0], K.edofs.shape[1] // 2
    node = np.arange(n)
    for end in (K.edofs[:, :w], K.edofs[:, w:]):
        low = np.where(end >= 0, end, n).min(axis=1)           # the end's smallest free dof
        ok = end >= 0
        np.minimum.at(node, end[ok], np.broadcast_to(low[:, None], end.shape)[ok])
    return node_amd_of_nodes(np.unique(node, return_inverse=True)[1].ravel(), *coupled_dofs(K))


def pattern_factor(K):
    """A :class:`PatternFactor` for the pattern of the element system ``K``, or None
    where femnet's CHOLMOD binding is not available (or ``K`` outgrows its 32-bit
    indices): the caller then factors through :func:`~femnet.solvers.base.make_solver`."""
    lib = _lean_library(K.shape[0], K) if _available_cholmod() == "cholmod" else None
    return None if lib is None else PatternFactor(lib, K)


def _permuted_lower(S, perm):
    """``tril(A(perm, perm))`` (CSC, 32-bit) from ``S = tril(A)`` (CSC, duplicate-free).

    Fresh arrays are kept to two of nnz: first touches of new memory are a
    large part of this step on a VM (R = 10 L: 5.1 M entries)."""
    n = S.shape[0]
    rank = np.empty(n, np.int32)
    rank[perm] = np.arange(n, dtype=np.int32)
    r = rank[S.indices]
    c = np.repeat(rank, np.diff(S.indptr))
    lo = np.minimum(r, c)
    np.maximum(r, c, out=r)
    del c
    out = sp.csc_matrix((S.data, (r, lo)), shape=(n, n))
    out.indices, out.indptr = out.indices.astype(np.int32, copy=False), out.indptr.astype(np.int32, copy=False)
    return out


def cholmod_matrix(K, d):
    """cvxopt sparse matrix of the lower triangle of ``D K D`` (``D = diag(d)``;
    cvxopt sums the duplicate triplets).  An element system writes its
    triplets straight into cvxopt's buffers (no numpy copy of them; R = 10 L:
    7.9 M triplets, 190 MB); a scipy matrix goes through
    :func:`scaled_triplets`."""
    from cvxopt import matrix, spmatrix
    n = K.shape[0]
    if hasattr(K, "n_lower_triplets"):
        m = K.n_lower_triplets()
        I, J, V = matrix(0, (m, 1), "i"), matrix(0, (m, 1), "i"), matrix(0.0, (m, 1))
        views = [np.asarray(x)[:, 0] for x in (I, J, V)]
        if views[0].dtype == np.int64:          # cvxopt's int_t: 64-bit on the usual platforms
            K.triplets(lower=True, scale=d, out=views)
            del views
            return spmatrix(V, I, J, (n, n))
        del I, J, V, views
    r, c, v = scaled_triplets(K, d, lower=True)
    return spmatrix(matrix(v), matrix(r.astype(np.int64)), matrix(c.astype(np.int64)), (n, n))


def _cvxopt(A, perm=None):
    """Factor the cvxopt matrix ``A`` (lower triangle read) in the order ``perm``
    (None: CHOLMOD's AMD); returns ``(solve, forward)``: ``B -> A^{-1} B`` and
    ``B -> L^{-1} P B`` (:mod:`femnet.solvers.blocksolve`: all columns in one
    CHOLMOD call where it can, else cvxopt's column-by-column solve)."""
    from cvxopt import cholmod, matrix

    from femnet.solvers.blocksolve import CHOLMOD_L, CHOLMOD_P, block_solver
    try:
        with stage("symbolic"):
            F = cholmod_symbolic(A, perm)
        with stage("numeric"):
            cholmod.numeric(A, F)
    except ArithmeticError as exc:
        raise _NotPD(str(exc)) from None
    bs = block_solver(F)
    if bs is not None:
        return (lambda B: bs.solve(F, B)), (lambda B: bs.forward(F, B))

    def by_column(*systems):
        def solve(B):
            X = matrix(np.asfortranarray(B, dtype=float))
            for sys in systems:
                cholmod.solve(F, X, sys=sys)
            return np.array(X).reshape(B.shape)
        return solve
    return by_column(0), by_column(CHOLMOD_P, CHOLMOD_L)


def cholmod_symbolic(A, perm=None):
    """cvxopt's CHOLMOD analysis of the cvxopt matrix ``A``: AMD, or the order ``perm``."""
    from cvxopt import cholmod, matrix
    if perm is None:
        return cholmod.symbolic(A)
    # nmethods = 1: CHOLMOD takes the given order instead of also trying AMD
    cholmod.options["nmethods"] = 1
    try:
        return cholmod.symbolic(A, p=matrix(perm.astype(np.int64, copy=False)))
    finally:
        del cholmod.options["nmethods"]


def _superlu(rows, cols, vals, n):
    from scipy.sparse.linalg import splu
    A = sp.csc_matrix((vals, (rows, cols)), shape=(n, n))
    try:
        lu = splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                  options=dict(SymmetricMode=True))
    except RuntimeError as exc:
        raise _NotPD(str(exc)) from None
    return lu.solve


#: backends that factor COO triplets (cvxopt's CHOLMOD takes its own matrix, :func:`_cvxopt`)
_BACKENDS = {"cholespy": _cholespy, "superlu": _superlu}


def _available_cholmod():
    """cvxopt's CHOLMOD (measured fastest, docs/performance.md), else cholespy, else SuperLU."""
    import importlib.util
    for name, module in (("cholmod", "cvxopt"), ("cholespy", "cholespy")):
        if importlib.util.find_spec(module) is not None:
            return name
    return "superlu"


for _name in ("cholmod", *_BACKENDS):
    register(_name, lambda K, _backend=_name, **opts: DirectSolver(K, backend=_backend, **opts))
