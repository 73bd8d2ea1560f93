"""Memory of the large solves: the peak-memory model of a solve (fitted in
:mod:`femnet.guard`, which refuses what cannot fit; the automatic solver
choice, :mod:`femnet.solvers.auto`, reads it too), the available memory,
and heap hygiene (freed pages handed back to the OS)."""

import math
from functools import lru_cache

#: fitted memory constants (:mod:`femnet.guard`): interpreter and imports, direct fill, AMG per dof
BASE_BYTES, DIRECT_BYTES, AMG_BYTES = 95e6, 125.0, 1.5e3

#: 3D fill of a direct factor grows faster than 2D's ``n log n``: peak RSS of a
#: CHOLMOD solve (AMD, the 3D ``auto`` ordering) of welded simple-cubic lattices
#: under the six strains (benchmarks/crossover3d.py: 0.22 / 0.53 / 1.34 / 2.57 /
#: 6.12 GB at 10k / 25k / 48k / 83k / 132k dofs) and of random rods (0.34 /
#: 5.59 GB at 29k / 123k) stays below ``BASE + c n^1.5`` with c = 150 bytes:
#: 17-19 % above the two largest, whose growth (n^1.9 from 83k to 132k) is
#: steeper than n^1.5, so the fit is measured only up to 1.3e5 dofs
DIRECT_BYTES_3D = 150.0
#: AMG-CG with the 6 rigid-body modes per node in 3D (0.31 / 0.79 GB at 25k / 83k dofs)
AMG_BYTES_3D = 8400.0


def solver_bytes(n_dof, solver="cholmod", dim=2):
    """Estimated peak memory in bytes of one solve with ``n_dof`` unknowns.

    ``solver`` is a name (``cholmod``, ``cholespy``, ``superlu``: direct;
    ``amg``: iterative) or a ``(name, options)`` pair; ``dim`` 2 or 3 (3D
    fill grows as ``n^1.5``, :data:`DIRECT_BYTES_3D`).
    """
    name = solver[0] if isinstance(solver, tuple) else str(solver).partition(":")[0]
    n = max(float(n_dof), 2.0)
    if name == "amg":
        return BASE_BYTES + (AMG_BYTES_3D if dim == 3 else AMG_BYTES) * n
    if dim == 3:
        return BASE_BYTES + DIRECT_BYTES_3D * n ** 1.5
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
