"""Atomic file writes: a reader (or a killed run) sees the old file or the new one, never half.

Every femnet writer (npz, VTU, HDF5 results, PNG, CSV) writes to a temporary
name in the destination's own folder (same file system, so the rename is
atomic) that keeps the destination's extension (matplotlib and meshio pick
the format from it), flushes it to disk and moves it over the destination
with :func:`os.replace`.  If the writer fails the temporary file is removed:
a refused or failed run leaves no output file behind.
"""

import contextlib
import os
import tempfile


@contextlib.contextmanager
def atomic_path(path):
    """Context manager yielding a temporary path that becomes ``path`` on success.

    Parameters
    ----------
    path : str or os.PathLike
        the destination file.

    Yields
    ------
    str
        a fresh name in the same folder with the same extension; write it
        inside the ``with`` block (by name, e.g. ``fig.savefig(tmp)``).

    Examples
    --------
    >>> with atomic_path("out.csv") as tmp:            # doctest: +SKIP
    ...     open(tmp, "w").write("a,b\\n")
    """
    path = os.fspath(path)
    folder, name = os.path.split(os.path.abspath(path))
    ext = os.path.splitext(name)[1]
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=f".tmp{ext}", dir=folder)
    os.close(fd)
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_open(path, mode="w", **kwargs):
    """``open`` for writing through :func:`atomic_path` (text ``"w"`` or binary ``"wb"``)."""
    with atomic_path(path) as tmp, open(tmp, mode, **kwargs) as fh:
        yield fh


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask
