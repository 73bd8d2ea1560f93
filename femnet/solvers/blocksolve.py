r"""Many-column triangular solves with cvxopt's CHOLMOD factor (the fallback path).

The direct solver calls CHOLMOD through femnet's own binding
(:mod:`femnet.solvers.cholmod`); this module serves the factors of
cvxopt's interface, used where that binding's layout check fails.

cvxopt's ``cholmod.solve(F, B)`` loops over the columns of ``B`` and calls
``cholmod_l_solve`` once per column (cvxopt 1.3.3, ``src/C/cholmod.c``), so a
supernodal factor is applied with level-2 BLAS, one vector at a time.  CHOLMOD
itself solves all columns of a dense ``B`` in one pass with level-3 BLAS: on a
W = 4 L periodic network (39 792 dofs) 96 columns take 0.14 s in one call
against 0.34-0.44 s through cvxopt (docs/performance.md).  This module calls
``cholmod_l_solve`` of the very library cvxopt is linked to (found among the
libraries loaded in this process) on the factor inside cvxopt's capsule, with
its own ``cholmod_common``.

Solves offered (``A = P^T L L^T P`` is the factored, scaled matrix):

* ``solve(F, B)``: ``A^{-1} B``;
* ``forward(F, B)``: ``L^{-1} P B``, half a solve.  Its column norms give the
  energy norm, :math:`\|L^{-1} P b\|^2 = b^T A^{-1} b`, which is what the
  solver's refinement needs to certify a residual;
* ``backward(F, W)``: ``P^T L^{-T} W``, the other half (the correction of a
  column whose certificate failed, from its forward half).

:func:`block_solver` returns ``None`` where the library cannot be found or the
check against cvxopt's own solve fails (once per process, on a small factor); callers then use cvxopt's column-by-column solve, which
gives the same results more slowly.
"""

import ctypes
import threading
from functools import lru_cache

import numpy as np

from femnet.solvers.cholmod import CHOLMOD_A, CHOLMOD_L, CHOLMOD_LT, CHOLMOD_P, CHOLMOD_PT, COMMON_BYTES, Dense
from femnet.solvers.cholmod import cvxopt_cholmod_path as _cvxopt_cholmod_library
from femnet.timing import stage

__all__ = ["BlockSolver", "block_solver", "CHOLMOD_A", "CHOLMOD_L", "CHOLMOD_LT", "CHOLMOD_P",
           "CHOLMOD_PT"]


class _FactorHead(ctypes.Structure):
    """The leading fields of ``cholmod_factor``: sizes and the fill-reducing permutation."""

    _fields_ = [("n", ctypes.c_size_t), ("minor", ctypes.c_size_t), ("Perm", ctypes.c_void_p)]


class BlockSolver:
    """``cholmod_l_solve`` on cvxopt factors (see the module docstring)."""

    def __init__(self, path):
        self.lib = lib = ctypes.CDLL(path)
        lib.cholmod_l_solve.restype = ctypes.POINTER(Dense)
        lib.cholmod_l_solve.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(Dense),
                                        ctypes.c_void_p]
        lib.cholmod_l_free_dense.argtypes = [ctypes.POINTER(ctypes.POINTER(Dense)), ctypes.c_void_p]
        self._local = threading.local()
        self._thread_common()                      # fails here, not at the first solve
        get = ctypes.pythonapi.PyCapsule_GetPointer
        get.restype, get.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
        name = ctypes.pythonapi.PyCapsule_GetName
        name.restype, name.argtypes = ctypes.c_char_p, [ctypes.py_object]
        self._pointer = lambda F: get(F, name(F))

    def _thread_common(self):
        """This thread's ``cholmod_common``: ctypes releases the GIL during the
        call, so threads (e.g. Dask's) must not share one."""
        c = getattr(self._local, "common", None)
        if c is None:
            c = ctypes.create_string_buffer(COMMON_BYTES)
            if not self.lib.cholmod_l_start(c):
                raise OSError("cholmod_l_start failed")
            self._local.common = c
        return c

    def _call(self, sys, F, B):
        B = np.asfortranarray(B, dtype=float)
        n, k = B.shape
        b = Dense(n, k, n * k, n, B.ctypes.data, None, 1, 0)     # xtype REAL, dtype DOUBLE
        with stage("triangular"):
            x = self.lib.cholmod_l_solve(sys, self._pointer(F), ctypes.byref(b), self._thread_common())
        if not x:
            raise ArithmeticError("cholmod_l_solve failed")
        try:
            buf = ctypes.cast(x.contents.x, ctypes.POINTER(ctypes.c_double))
            return np.ctypeslib.as_array(buf, shape=(k, n)).copy().T      # (n, k), Fortran order
        finally:
            self.lib.cholmod_l_free_dense(ctypes.byref(x), self._thread_common())

    def solve(self, F, B):
        """``A^{-1} B`` for ``B`` (n, k)."""
        return self._call(CHOLMOD_A, F, B)

    def forward(self, F, B):
        """``L^{-1} P B`` for ``B`` (n, k): the permutation as a numpy gather."""
        B = np.asfortranarray(B)
        PB = np.take(B.T, self.permutation(F), axis=1).T        # gathers within columns
        return self._call(CHOLMOD_L, F, PB)

    def backward(self, F, W):
        """``P^T L^{-T} W`` for ``W`` (n, k): the other half of :meth:`solve`."""
        Y = self._call(CHOLMOD_LT, F, W)
        X = np.empty_like(Y, order="F")
        X[self.permutation(F)] = Y
        return X

    def permutation(self, F):
        """The factor's fill-reducing order ``p``: ``(P b)_i = b_{p_i}``."""
        head = _FactorHead.from_address(self._pointer(F))
        buf = ctypes.cast(head.Perm, ctypes.POINTER(ctypes.c_int64))
        return np.ctypeslib.as_array(buf, shape=(head.n,)).copy()


@lru_cache(maxsize=1)
def _load():
    try:
        path = _cvxopt_cholmod_library()
        return BlockSolver(path) if path else None
    except (OSError, AttributeError, ImportError):
        return None


def block_solver(F):
    """The :class:`BlockSolver` for the cvxopt factor ``F``, or ``None``.

    The library is checked once per process on a small factor of its own
    (:func:`_agrees`), so the check costs nothing at any network size.
    """
    return _checked()


@lru_cache(maxsize=1)
def _checked():
    bs = _load()
    return bs if bs is not None and _agrees(bs) else None


def _agrees(bs, n=60):
    """Solve, forward and backward solve of ``bs`` against cvxopt's own (``sys =
    A``, then ``P`` and ``L``) on a random sparse SPD matrix that CHOLMOD reorders."""
    from cvxopt import cholmod, matrix, spmatrix
    rng = np.random.default_rng(0)
    r = rng.integers(0, n, 4 * n)
    c = rng.integers(0, n, 4 * n)
    lo = np.maximum(r, c), np.minimum(r, c)
    rows = np.concatenate([lo[0], np.arange(n)])
    cols = np.concatenate([lo[1], np.arange(n)])
    vals = np.concatenate([rng.uniform(-1, 1, 4 * n), np.full(n, 4.0 * n)])
    A = spmatrix(matrix(vals), matrix(rows.astype(np.int64)), matrix(cols.astype(np.int64)), (n, n))
    F = cholmod.symbolic(A)
    cholmod.numeric(A, F)
    b = rng.standard_normal((n, 3))
    ref, fwd = matrix(b.copy()), matrix(b.copy())
    cholmod.solve(F, ref)
    cholmod.solve(F, fwd, sys=CHOLMOD_P)
    cholmod.solve(F, fwd, sys=CHOLMOD_L)
    try:
        x, y = bs.solve(F, b), bs.forward(F, b)
        z = bs.backward(F, y)
    except ArithmeticError:
        return False

    def close(u, v):
        v = np.array(v)
        return bool(np.linalg.norm(u - v) <= 1e-12 * np.linalg.norm(v))
    return (close(x, ref) and close(y, fwd) and close(z, ref)
            and not np.array_equal(bs.permutation(F), np.arange(n)))
