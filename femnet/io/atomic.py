"""Atomic file writes: a reader (or a killed run) sees the old file or the new one, never half.

Every femnet writer (npz, VTU, HDF5 results, PNG, CSV) writes to a temporary
name in the destination's own folder (same file system, so the rename is
atomic) that keeps the destination's extension (matplotlib and meshio pick
the format from it), flushes it to disk and moves it over the destination
with :func:`os.replace`.  If the writer fails the temporary file is removed:
a refused or failed run leaves no output file behind.

Only regular files are written: a destination that exists and is a
directory, FIFO, device or socket is refused (replacing it would destroy
it, or a reader waiting on the FIFO would never see the data).  A symbolic
link is followed: the file it points to is replaced (the temporary file is
made in the target's folder) and the link stays a link.
"""

import contextlib
import os
import tempfile


def fsync_file(path):
    """Flush the file ``path`` to disk (before it is renamed into place)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path):
    """Context manager yielding a temporary path that becomes ``path`` on success.

    Parameters
    ----------
    path : str or os.PathLike
        the destination file: a regular file, a new name, or a symlink to one.

    Raises
    ------
    FemnetError
        ``path`` exists and is not a regular file (nor a link to one).

    Yields
    ------
    str
        a fresh name in the destination's folder (a symlink's target's) with
        the same extension; write it inside the ``with`` block (by name,
        e.g. ``fig.savefig(tmp)``).

    Examples
    --------
    >>> with atomic_path("out.csv") as tmp:            # doctest: +SKIP
    ...     open(tmp, "w").write("a,b\\n")
    """
    given = os.fspath(path)
    path = os.path.realpath(given)
    # exists/isfile follow symlinks; a resolved path that is still a link is a loop
    if (os.path.exists(given) and not os.path.isfile(given)) or os.path.islink(path):
        from femnet.errors import FemnetError
        raise FemnetError(f"{given}: exists and is not a regular file; not replaced")
    folder, name = os.path.split(path)
    ext = os.path.splitext(name)[1]
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=f".tmp{ext}", dir=folder)
    os.close(fd)
    try:
        yield tmp
        fsync_file(tmp)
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
