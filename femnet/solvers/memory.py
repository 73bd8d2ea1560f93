"""Heap hygiene of the large solves: freed pages handed back to the OS."""

from functools import lru_cache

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
