"""Memory of the large solves: the peak-memory model of a solve (fitted in
:mod:`femnet.guard`, which refuses what cannot fit; the automatic solver
choice, :mod:`femnet.solvers.auto`, reads it too), the available memory,
and heap hygiene (freed pages handed back to the OS)."""

import math
from functools import lru_cache

#: fitted memory constants (:mod:`femnet.guard`): interpreter and imports, direct fill, AMG per dof
BASE_BYTES, DIRECT_BYTES, AMG_BYTES = 95e6, 125.0, 1.5e3

#: 3D direct solve of random rods (the 3D ``auto`` ordering: AMD below 1e5 dofs,
#: the cheaper of AMD and nested dissection above): peak RSS ``BASE + c (n/1e5)^p f``
#: with ``f`` = :func:`rods_fill` of the density, fitted to the bulk tensor's peaks
#: (``femnet bulk --dim 3``, docs/3d.md "Memory guard"; ``n`` the estimated dofs of
#: :func:`femnet.guard.box_dofs`); ``p`` is the growth of CHOLMOD's analysed factor
#: of rods under nested dissection (1.45-1.48 from 6.5e4 to 3.9e5 dofs)
DIRECT_BYTES_3D, DIRECT_EXPONENT_3D = 1.19e9, 1.46
#: the factor of random rods at L/l_c grows like ``(L/l_c / 6)^RODS_FILL_EXPONENT`` at
#: fixed dofs (CHOLMOD's analysis: 1.585x from L/l_c 6 to 8 at 2.0e5 dofs), and like
#: ``(D / (0.05 l_c))^CAPTURE_FILL_EXPONENT`` with the capture distance ``D`` (fewer,
#: sparser rods at larger D: 2.2x less fill at D = 0.2 l_c than at 0.05 l_c, same dofs)
RODS_FILL_EXPONENT, CAPTURE_FILL_EXPONENT = 1.6, -0.57
#: AMG-CG with the 6 rigid-body modes per node in 3D (0.31 / 0.79 GB at 25k / 83k dofs)
AMG_BYTES_3D = 8400.0


def rods_fill(L_over_lc, capture_over_lc=0.05):
    """Relative fill of the direct factor of 3D random rods at density ``L_over_lc``
    and capture distance ``capture_over_lc`` l_c (1 at L/l_c = 6 and the default
    0.05 l_c; :data:`RODS_FILL_EXPONENT`, :data:`CAPTURE_FILL_EXPONENT`)."""
    return ((float(L_over_lc) / 6.0) ** RODS_FILL_EXPONENT
            * (float(capture_over_lc) / 0.05) ** CAPTURE_FILL_EXPONENT)


def solver_bytes(n_dof, solver="cholmod", dim=2, fill=1.0):
    """Estimated peak memory in bytes of one solve with ``n_dof`` unknowns.

    ``solver`` is a name (``cholmod``, ``cholespy``, ``superlu``: direct;
    ``amg``: iterative) or a ``(name, options)`` pair; ``dim`` 2 or 3 (3D:
    the fit of random rods, ``n^1.46``, :data:`DIRECT_BYTES_3D`, times
    ``fill``, e.g. :func:`rods_fill`; other 3D networks are checked on
    CHOLMOD's analysis of their own factor, :mod:`femnet.solvers.cholmod`).
    """
    name = solver[0] if isinstance(solver, tuple) else str(solver).partition(":")[0]
    n = max(float(n_dof), 2.0)
    if name == "amg":
        return BASE_BYTES + (AMG_BYTES_3D if dim == 3 else AMG_BYTES) * n
    if dim == 3:
        return BASE_BYTES + DIRECT_BYTES_3D * (n / 1e5) ** DIRECT_EXPONENT_3D * float(fill)
    return BASE_BYTES + DIRECT_BYTES * n * math.log2(n)


def available_bytes():
    """``MemAvailable`` from ``/proc/meminfo`` in bytes (``None`` where unreadable)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    return None


#: :func:`release_freed_memory` trims only before allocations at least this large
RELEASE_MIN_BYTES = 16 << 20


def release_freed_memory(nbytes):
    """Hand freed heap pages back to the OS before an allocation of ``nbytes``
    (glibc's ``malloc_trim``; a no-op elsewhere, and below
    :data:`RELEASE_MIN_BYTES`).

    glibc keeps freed blocks below its mmap threshold (which it raises up
    to 32 MB as large arrays are freed) in the heap, so the RSS of a large
    solve ratchets up with every transient copy.  The direct solver calls
    this between its large steps: at R = 10 L it returned ~100 MB left by
    METIS and the triplets before the factorization.  A trim walks the
    whole heap (0.7-1.9 ms measured in an ensemble worker), so small
    systems skip it.  No allocator setting is changed.
    """
    trim = _malloc_trim() if nbytes >= RELEASE_MIN_BYTES else None
    if trim is not None:
        trim(0)


@lru_cache(maxsize=1)
def _malloc_trim():
    import ctypes
    import ctypes.util
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").malloc_trim
    except (OSError, AttributeError):
        return None
