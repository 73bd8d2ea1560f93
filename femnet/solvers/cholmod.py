r"""CHOLMOD's supernodal Cholesky factor, called directly.

cvxopt's ``cholmod`` module is how femnet has always reached CHOLMOD, but its
interface costs memory where the factor is largest: it takes only triplets,
binds only CHOLMOD's 64-bit-index routines and always hands CHOLMOD the lower
triangle in the original order, which ``cholmod_factorize`` then copies
twice (``A(p,p)'`` and its transpose) before a supernodal factorization
(``Cholesky/cholmod_factorize.c``).  At R = 10 L that is ~100 MB of copies of
``A`` alive beside the 430 MB factor.

This module calls the very ``libcholmod`` that cvxopt's wheel ships, through
ctypes, with compressed columns that femnet builds itself:

* the caller passes ``S = tril(A(p, p))``, already permuted by its own
  fill-reducing order ``p`` (CSC, 32-bit indices), and CHOLMOD factors it in
  its natural order: ``cholmod_factorize`` then reads ``S`` in place (no
  copy); ``p`` is then written into the factor, so that CHOLMOD's solves
  apply it as for an ordering of its own;
* or CHOLMOD postorders the caller's ``p`` first, and the caller builds
  ``S`` in that final order (:meth:`Library.factor`);
* or CHOLMOD orders ``A`` by its own AMD (``p = None``), as cvxopt does.

Solves offered, ``A = P^T L L^T P`` (:class:`Factor`): ``solve(B)`` gives
``A^{-1} B`` for all columns in one call (level-3 BLAS) and ``forward(B)``
gives ``L^{-1} P B``, half a solve, whose column norms are the energy norm
``b^T A^{-1} b`` that the solver's certificate needs; ``backward(W)`` the
other half, ``P^T L^{-T} W``.

The structs are those of ``cholmod_core.h`` (CHOLMOD 3.x).  Their layout is
checked when the library is loaded: every default that ``cholmod_start``
writes into a ``cholmod_common`` must read back at its offset here, and a
first factor of a small matrix must agree with a dense Cholesky solve.
:func:`library` returns ``None`` where the library is missing or a check
fails; the solver then uses cvxopt's own interface (same results, more
memory).
"""

import ctypes as C
import glob
import os
import threading
from functools import lru_cache

import numpy as np

from femnet.solvers.memory import available_bytes, release_freed_memory
from femnet.timing import stage

#: ``sys`` codes of ``cholmod_solve`` (cholmod.h, stable since CHOLMOD 1.0)
CHOLMOD_A, CHOLMOD_L, CHOLMOD_LT, CHOLMOD_P, CHOLMOD_PT = 0, 4, 5, 7, 8
#: ``method[].ordering`` / ``L->ordering`` codes, ``Common->supernodal`` and ``status`` codes
NATURAL, GIVEN, AMD = 0, 1, 2
SUPERNODAL = 2
NOT_POSDEF, TOO_LARGE, OUT_OF_MEMORY = 1, -3, -2
#: femnet's own status: the analysed factor does not fit in the available memory (refused
#: before the numeric factorization, :meth:`Factor.__init__`)
EXCEEDS_MEMORY = -100
#: a solve trims the heap (:func:`~femnet.solvers.memory.release_freed_memory`) before
#: its (n, k) workspace only from this size on: the many-column solves of a greens block
#: (31 MB at W = 4 L) reallocate what a trim returns, whose page faults cost 0.06-0.08 s of
#: a 0.6 s solve (measured), while a large network's few columns stay below it
SOLVE_RELEASE_BYTES = 256 << 20
#: factors from this many bytes on are checked against ``MemAvailable`` after the analysis
CHECK_MEMORY_BYTES = 256 << 20
#: a ``cholmod_common`` is allocated this large (3 KB in CHOLMOD 3) so that a
#: larger struct of another version cannot overrun it before the check
COMMON_BYTES = 1 << 16


class _Method(C.Structure):
    _fields_ = [("lnz", C.c_double), ("fl", C.c_double), ("prune_dense", C.c_double),
                ("prune_dense2", C.c_double), ("nd_oksep", C.c_double), ("other_1", C.c_double * 4),
                ("nd_small", C.c_size_t), ("other_2", C.c_size_t * 4), ("aggressive", C.c_int),
                ("order_for_lu", C.c_int), ("nd_compress", C.c_int), ("nd_camd", C.c_int),
                ("nd_components", C.c_int), ("ordering", C.c_int), ("other_3", C.c_size_t * 4)]


class _Common(C.Structure):
    """The leading fields of ``cholmod_common``, up to the statistics used here."""

    _fields_ = [("dbound", C.c_double), ("grow0", C.c_double), ("grow1", C.c_double),
                ("grow2", C.c_size_t), ("maxrank", C.c_size_t), ("supernodal_switch", C.c_double),
                ("supernodal", C.c_int), ("final_asis", C.c_int), ("final_super", C.c_int),
                ("final_ll", C.c_int), ("final_pack", C.c_int), ("final_monotonic", C.c_int),
                ("final_resymbol", C.c_int), ("zrelax", C.c_double * 3), ("nrelax", C.c_size_t * 3),
                ("prefer_zomplex", C.c_int), ("prefer_upper", C.c_int),
                ("quick_return_if_not_posdef", C.c_int), ("prefer_binary", C.c_int),
                ("print", C.c_int), ("precise", C.c_int), ("try_catch", C.c_int),
                ("error_handler", C.c_void_p), ("nmethods", C.c_int), ("current", C.c_int),
                ("selected", C.c_int), ("method", _Method * 10), ("postorder", C.c_int),
                ("default_nesdis", C.c_int), ("metis_memory", C.c_double),
                ("metis_dswitch", C.c_double), ("metis_nswitch", C.c_size_t), ("nrow", C.c_size_t),
                ("mark", C.c_int64), ("iworksize", C.c_size_t), ("xworksize", C.c_size_t),
                ("Flag", C.c_void_p), ("Head", C.c_void_p), ("Xwork", C.c_void_p),
                ("Iwork", C.c_void_p), ("itype", C.c_int), ("dtype", C.c_int),
                ("no_workspace_reallocate", C.c_int), ("status", C.c_int), ("fl", C.c_double),
                ("lnz", C.c_double), ("anz", C.c_double)]


#: what ``cholmod_start`` writes (``Core/cholmod_common.c``, ``cholmod_defaults``)
_DEFAULTS = {"dbound": 0.0, "grow0": 1.2, "grow1": 1.2, "grow2": 5, "maxrank": 8,
             "supernodal_switch": 40.0, "supernodal": 1, "final_asis": 1, "final_super": 1,
             "final_ll": 0, "final_pack": 1, "final_monotonic": 1, "final_resymbol": 0,
             "prefer_zomplex": 0, "prefer_upper": 1, "quick_return_if_not_posdef": 0,
             "prefer_binary": 0, "print": 3, "precise": 0, "try_catch": 0, "error_handler": None,
             "nmethods": 0, "postorder": 1, "default_nesdis": 0, "status": 0, "dtype": 0}


class _Sparse(C.Structure):
    _fields_ = [("nrow", C.c_size_t), ("ncol", C.c_size_t), ("nzmax", C.c_size_t),
                ("p", C.c_void_p), ("i", C.c_void_p), ("nz", C.c_void_p), ("x", C.c_void_p),
                ("z", C.c_void_p), ("stype", C.c_int), ("itype", C.c_int), ("xtype", C.c_int),
                ("dtype", C.c_int), ("sorted", C.c_int), ("packed", C.c_int)]


class _Factor(C.Structure):
    _fields_ = [("n", C.c_size_t), ("minor", C.c_size_t), ("Perm", C.c_void_p),
                ("ColCount", C.c_void_p), ("IPerm", C.c_void_p), ("nzmax", C.c_size_t),
                ("p", C.c_void_p), ("i", C.c_void_p), ("x", C.c_void_p), ("z", C.c_void_p),
                ("nz", C.c_void_p), ("next", C.c_void_p), ("prev", C.c_void_p),
                ("nsuper", C.c_size_t), ("ssize", C.c_size_t), ("xsize", C.c_size_t),
                ("maxcsize", C.c_size_t), ("maxesize", C.c_size_t), ("super", C.c_void_p),
                ("pi", C.c_void_p), ("px", C.c_void_p), ("s", C.c_void_p), ("ordering", C.c_int),
                ("is_ll", C.c_int), ("is_super", C.c_int), ("is_monotonic", C.c_int),
                ("itype", C.c_int), ("xtype", C.c_int), ("dtype", C.c_int), ("useGPU", C.c_int)]


class Dense(C.Structure):
    """``cholmod_dense`` (real, double, column-major): the ctypes layout of
    CHOLMOD's dense matrix, shared by this binding and
    :mod:`femnet.solvers.blocksolve`."""

    _fields_ = [("nrow", C.c_size_t), ("ncol", C.c_size_t), ("nzmax", C.c_size_t),
                ("d", C.c_size_t), ("x", C.c_void_p), ("z", C.c_void_p),
                ("xtype", C.c_int), ("dtype", C.c_int)]


def cvxopt_cholmod_path():
    """Path of the ``libcholmod`` that cvxopt's ``cholmod`` extension is linked to."""
    import importlib

    import cvxopt
    importlib.import_module("cvxopt.cholmod")        # loads the library
    here = os.path.dirname(cvxopt.__file__)
    for pattern in ("../cvxopt.libs/libcholmod*", ".dylibs/libcholmod*"):
        found = sorted(glob.glob(os.path.join(here, pattern)))
        if found:
            return found[0]
    try:                                            # conda / system builds: as loaded
        with open("/proc/self/maps") as f:
            paths = {line.split()[-1] for line in f if "libcholmod" in line}
    except OSError:
        return None
    return sorted(paths)[0] if len(paths) == 1 else None


class FactorError(Exception):
    """CHOLMOD refused the factorization: ``status`` is its code."""

    def __init__(self, status, message):
        super().__init__(message)
        self.status = status


class Library:
    """The 32-bit-index routines (``cholmod_*``) of one ``libcholmod``."""

    def __init__(self, path):
        self.lib = lib = C.CDLL(path)
        P = C.c_void_p
        lib.cholmod_start.argtypes = [P]
        lib.cholmod_analyze.restype = C.POINTER(_Factor)
        lib.cholmod_analyze.argtypes = [C.POINTER(_Sparse), P]
        lib.cholmod_analyze_p.restype = C.POINTER(_Factor)
        lib.cholmod_analyze_p.argtypes = [C.POINTER(_Sparse), P, P, C.c_size_t, P]
        lib.cholmod_factorize.argtypes = [C.POINTER(_Sparse), C.POINTER(_Factor), P]
        lib.cholmod_free_factor.argtypes = [C.POINTER(C.POINTER(_Factor)), P]
        lib.cholmod_free_work.argtypes = [P]
        D = C.POINTER(C.POINTER(Dense))
        lib.cholmod_solve2.argtypes = [C.c_int, C.POINTER(_Factor), C.POINTER(Dense), P, D, P, D, D, P]
        lib.cholmod_free_dense.argtypes = [C.POINTER(C.POINTER(Dense)), P]
        self._local = threading.local()

    def common(self):
        """This thread's ``cholmod_common`` (ctypes releases the GIL during a
        call, so threads must not share one), set up for femnet: supernodal
        LL', no messages on stdout, one ordering (set per factor)."""
        c = getattr(self._local, "common", None)
        if c is None:
            buf = C.create_string_buffer(COMMON_BYTES)
            if not self.lib.cholmod_start(buf):
                raise OSError("cholmod_start failed")
            c = _Common.from_buffer(buf)
            bad = [k for k, v in _DEFAULTS.items() if getattr(c, k) != v]
            bad += [] if (tuple(c.zrelax), tuple(c.nrelax)) == ((0.8, 0.1, 0.05), (4, 16, 48)) else ["relax"]
            m = c.method
            bad += [] if (m[0].ordering, m[1].ordering, m[0].prune_dense, m[0].nd_small,
                          c.itype) == (GIVEN, AMD, 10.0, 200, 0) else ["method"]
            if bad:
                raise OSError(f"cholmod_common layout differs ({', '.join(bad)})")
            c.supernodal, c.print, c.nmethods = SUPERNODAL, 0, 1
            c._buffer = buf
            self._local.common = c
        return c

    def factor(self, S, perm=None, permute=None, keep_pattern=False):
        """:class:`Factor` of ``A`` from scipy CSC lower triangles (32-bit
        indices, duplicate-free):

        * ``perm`` None: ``S = tril(A)``, ordered by CHOLMOD's AMD (CHOLMOD
          copies ``S`` permuted);
        * ``perm`` given, ``permute`` None: ``S = tril(A(perm, perm))``,
          factored in place in this order;
        * both given: ``S = tril(A)``; CHOLMOD postorders ``perm``'s
          elimination tree (bigger supernodes: a faster factor, more fill
          from amalgamation), and ``permute(p)`` must return
          ``tril(A(p, p))`` for that final order, which is factored in place.
        """
        return Factor(self, S, perm, permute, keep_pattern)

    def analyze(self, S, natural=False):
        """CHOLMOD's symbolic analysis of ``tril(A) = S`` (scipy CSC, 32-bit),
        ordered by its AMD or, ``natural``, as it is; no numeric factor.
        Returns ``(flops, lnz, stored)``: the factorization's flops, the
        nonzeros of L and the entries its supernodes will hold together with
        its largest update block (8 bytes each);
        :class:`FactorError` (``TOO_LARGE``) where they outgrow 32-bit indices."""
        c = self.common()
        c.method[0].ordering, c.postorder = (NATURAL, 0) if natural else (AMD, 1)
        s = _sparse(S)
        L = self.lib.cholmod_analyze(C.byref(s), C.byref(c))
        if not L:
            raise FactorError(c.status, f"cholmod_analyze failed (status {c.status})")
        out = (float(c.fl), float(c.lnz), int(L.contents.xsize) + int(L.contents.maxcsize))
        self.lib.cholmod_free_factor(C.byref(L), C.byref(c))
        return out


def _sparse(S):
    if S.indices.dtype != np.int32 or S.indptr.dtype != np.int32:
        raise TypeError("S needs 32-bit indices")
    return _Sparse(S.shape[0], S.shape[1], S.nnz, S.indptr.ctypes.data, S.indices.ctypes.data,
                   None, S.data.ctypes.data, None, -1, 0, 1, 0, int(S.has_sorted_indices), 1)


class Factor:
    """``A = P^T L L^T P`` held by CHOLMOD (see :meth:`Library.factor`).

    Attributes: ``n``; ``perm`` (n,) the order ``P`` (``(P b)_i = b_{perm_i}``);
    ``lnz`` and ``flops``, CHOLMOD's count of the nonzeros of L and of the
    factorization's flops (before supernodal amalgamation); ``stored``, the
    entries its supernodes hold (with amalgamation's zeros and the upper
    halves of the diagonal blocks: 8 bytes each); ``ordering``
    ``"given"``, ``"given+postorder"`` or ``"amd"``.
    """

    def __init__(self, lib, S, perm=None, permute=None, keep_pattern=False):
        self._lib = lib
        c = lib.common()
        self.n = S.shape[0]
        if perm is None:                          # AMD, then CHOLMOD's postorder
            c.method[0].ordering, c.postorder, self.ordering = AMD, 1, "amd"
        elif permute is None:                     # S is already A(perm, perm): as it is
            c.method[0].ordering, c.postorder, self.ordering = NATURAL, 0, "given"
        else:                                     # perm, then CHOLMOD's postorder
            c.method[0].ordering, c.postorder, self.ordering = GIVEN, 1, "given+postorder"
        s = _sparse(S)
        with stage("symbolic"):
            if permute is None:
                L = lib.lib.cholmod_analyze(C.byref(s), C.byref(c))
            else:
                perm = np.ascontiguousarray(perm, dtype=np.int32)
                L = lib.lib.cholmod_analyze_p(C.byref(s), perm.ctypes.data, None, 0, C.byref(c))
        if not L:
            raise FactorError(c.status, f"cholmod_analyze failed (status {c.status})")
        self._L = L
        self.lnz, self.flops = c.lnz, c.fl
        f = L.contents
        # the supernodes' entries, the largest update block of the numeric factorization,
        # and S and its copy
        need = 8.0 * (f.xsize + f.maxcsize) + 12.0 * S.nnz
        avail = available_bytes() if need >= CHECK_MEMORY_BYTES else None
        if avail is not None and need > avail:
            raise FactorError(EXCEEDS_MEMORY, f"the Cholesky factor needs {need / 1e9:.3g} GB "
                              f"({f.xsize:.3g} entries by CHOLMOD's analysis), more than the "
                              f"{avail / 1e9:.3g} GB available")
        pbuf = np.ctypeslib.as_array(C.cast(f.Perm, C.POINTER(C.c_int32)), shape=(self.n,))
        if permute is not None:
            # factor S = A(P, P), built by the caller in CHOLMOD's final
            # (postordered) order, in its natural order: read in place, no copy
            perm = pbuf.copy()
            with stage("matrix"):
                S = permute(perm)
            s = _sparse(S)
            f.ordering = NATURAL
        # the pattern, for refactor (only where asked: 20 MB at R = 10 L)
        self._pattern = (S.indptr.copy(), S.indices.copy()) if keep_pattern else None
        self._numeric(s)
        self.stored = int(f.xsize)
        if perm is not None:
            # CHOLMOD factored A(perm, perm) in its natural order; from now on
            # it applies perm itself in its solves (x = A^-1 b: y = b[perm],
            # x[perm] = L^-T L^-1 y), as for an ordering of its own
            pbuf[:] = perm
            f.ordering = GIVEN
        self.perm = pbuf.copy()

    def _numeric(self, s):
        """``cholmod_factorize`` of the :class:`_Sparse` ``s`` into the analysed ``L``."""
        lib, c, f = self._lib, self._lib.common(), self._L.contents
        with stage("numeric"):
            ok = lib.lib.cholmod_factorize(C.byref(s), self._L, C.byref(c))
        if c.status == NOT_POSDEF or f.minor < f.n:
            raise FactorError(NOT_POSDEF, f"not positive definite (column {f.minor} of {f.n})")
        if not ok or c.status < 0:
            raise FactorError(c.status, f"cholmod_factorize failed (status {c.status})")
        if (f.n, f.is_super, f.is_ll, f.itype, f.xtype, f.dtype) != (self.n, 1, 1, 0, 1, 0):
            raise FactorError(-4, "cholmod_factor layout differs")
        lib.lib.cholmod_free_work(C.byref(c))      # the factorization's workspace (R = 10 L: ~15 MB)

    @property
    def keeps_pattern(self):
        """Whether the factor was built with ``keep_pattern`` (it can :meth:`refactor`)."""
        return self._pattern is not None

    def same_pattern(self, S):
        """Whether ``S`` has the compressed-column pattern of the matrix this factor was built from."""
        if self._pattern is None:
            return False
        indptr, indices = self._pattern
        return S.shape == (self.n, self.n) and np.array_equal(S.indptr, indptr) \
            and np.array_equal(S.indices, indices)

    def refactor(self, S):
        """Factor a new matrix of the same pattern with the same analysis (order,
        supernodes): ``S`` as for the first factorization (``tril(A)`` for
        ``"amd"``; ``tril(A(perm, perm))`` in :attr:`perm`'s order otherwise).
        Newton's tangents change values, not pattern: this skips the symbolic
        analysis (AMD and the supernodal structure), a third of a factorization
        at 14k dofs (docs/performance.md)."""
        if not self.same_pattern(S):
            raise ValueError("refactor needs the pattern of the first matrix")
        f = self._L.contents
        natural = self.ordering != "amd"
        if natural:                                # S is in the factor's order: read it in place
            f.ordering = NATURAL
        try:
            self._numeric(_sparse(S))
        finally:
            if natural:
                f.ordering = GIVEN

    def __del__(self):
        L = getattr(self, "_L", None)
        if L:
            try:
                self._lib.lib.cholmod_free_factor(C.byref(L), C.byref(self._lib.common()))
            except Exception:                     # interpreter shutdown: the OS frees it
                pass

    def _call(self, sys, B, out=None):
        """``cholmod_solve2`` of the (n, k) Fortran array ``B`` into ``out``
        (a new Fortran array if None; ``B`` itself may be given: a supernodal
        solve reads all of ``B`` into its workspace before it writes ``X``,
        ``Cholesky/cholmod_solve.c``).  CHOLMOD writes into numpy's memory
        (its ``X`` has the size CHOLMOD wants, so it is used, never freed);
        only its workspace ``Y`` (n, k) is its own, freed at once."""
        n, k = B.shape
        if 8 * n * k >= SOLVE_RELEASE_BYTES:
            release_freed_memory(8 * n * k)        # before CHOLMOD's (n, k) workspace
        out = np.empty((n, k), order="F") if out is None else out
        b = Dense(n, k, n * k, n, B.ctypes.data, None, 1, 0)     # xtype REAL, dtype DOUBLE
        x = Dense(n, k, n * k, n, out.ctypes.data, None, 1, 0)
        X, Y, E = C.pointer(x), C.POINTER(Dense)(), C.POINTER(Dense)()
        c = self._lib.common()
        lib = self._lib.lib
        with stage("triangular"):
            ok = lib.cholmod_solve2(sys, self._L, C.byref(b), None, C.byref(X), C.byref(C.c_void_p()),
                                    C.byref(Y), C.byref(E), C.byref(c))
        for W in (Y, E):
            if W:
                lib.cholmod_free_dense(C.byref(W), C.byref(c))
        if not ok or C.addressof(X.contents) != C.addressof(x):
            raise FactorError(c.status, f"cholmod_solve2 failed (status {c.status})")
        return out

    def solve(self, B, overwrite=False):
        """``A^{-1} B`` for ``B`` (n, k), in Fortran order; ``overwrite``: into
        ``B``'s memory where ``B`` is a Fortran float array."""
        F = np.asfortranarray(B, dtype=float)
        return self._call(CHOLMOD_A, F, F if overwrite or F is not B else None)

    def forward(self, B):
        """``L^{-1} P B`` for ``B`` (n, k): ``|L^{-1} P b|^2 = b^T A^{-1} b``."""
        B = np.asfortranarray(B, dtype=float)
        PB = np.take(B.T, self.perm, axis=1).T          # gathers within columns
        return self._call(CHOLMOD_L, PB, PB)

    def backward(self, W):
        """``P^T L^{-T} W`` for ``W`` (n, k): the other half of a solve, so that
        ``backward(forward(B))`` is ``A^{-1} B``."""
        Y = self._call(CHOLMOD_LT, np.asfortranarray(W, dtype=float))
        X = np.empty_like(Y, order="F")
        X[self.perm] = Y                                # (P^T y)_{p_i} = y_i
        return X


@lru_cache(maxsize=1)
def library():
    """The checked :class:`Library` of cvxopt's ``libcholmod``, or ``None``.

    Checked once per process: the ``cholmod_common`` defaults (in
    :meth:`Library.common`) and a factor of a small SPD matrix in each of
    :meth:`Library.factor`'s three modes, against numpy's dense solve and
    energy norm.
    """
    try:
        path = cvxopt_cholmod_path()
        lib = Library(path) if path else None
        return lib if lib is not None and _agrees(lib) else None
    except (OSError, AttributeError, ImportError, FactorError, TypeError):
        return None


def _agrees(lib, n=60):
    import scipy.sparse as sp
    rng = np.random.default_rng(0)
    A = sp.random(n, n, density=0.08, random_state=rng)
    A = (A + A.T + sp.identity(n) * 4.0 * n).tocsc()
    dense = A.toarray()
    b = rng.standard_normal((n, 3))
    ref = np.linalg.solve(dense, b)
    energy = np.sum(b * ref, axis=0)
    p = rng.permutation(n).astype(np.int32)
    def lower(M):
        S = sp.tril(M).tocsc()
        S.indices, S.indptr = S.indices.astype(np.int32), S.indptr.astype(np.int32)
        return S
    for perm, M, permute in ((None, A, None), (p, A[p][:, p], None),
                             (p, A, lambda q: lower(A[q][:, q]))):
        F = lib.factor(lower(M), perm, permute)
        x, y = F.solve(b), F.forward(b)
        z = F.backward(y)
        if not (np.linalg.norm(x - ref) <= 1e-12 * np.linalg.norm(ref)
                and np.linalg.norm(z - ref) <= 1e-12 * np.linalg.norm(ref)
                and np.allclose(np.sum(y * y, axis=0), energy, rtol=1e-12, atol=0)):
            return False
    return True
