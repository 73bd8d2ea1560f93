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
import hashlib
import os
import tempfile

#: the longest file name (bytes) most file systems take
NAME_MAX = 255


def _cut(text, limit):
    """``text`` cut to at most ``limit`` bytes of UTF-8 (whole characters)."""
    return text.encode()[:max(limit, 0)].decode(errors="ignore")


def sibling(path, suffix):
    """``path + suffix`` (``run.h5.lock``), or where that name would exceed
    :data:`NAME_MAX` bytes -- a legal long ``path`` -- a shorter name in the same
    folder: ``.`` + the start of the name + a hash of the whole name + ``suffix``
    (the same every time for one ``path``, distinct for two)."""
    folder, name = os.path.split(os.fspath(path))
    if len((name + suffix).encode()) <= NAME_MAX:
        return os.fspath(path) + suffix
    digest = hashlib.sha256(name.encode()).hexdigest()[:16]
    return os.path.join(folder, "." + _cut(name, NAME_MAX - len(suffix.encode()) - 18) + "." + digest + suffix)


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
    suffix = f".tmp{ext}"       # the prefix cut so that a legal long name keeps a legal temporary one
    prefix = "." + _cut(name, NAME_MAX - len(suffix.encode()) - 10) + "."
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=folder)
    os.close(fd)
    try:
        yield tmp
        fsync_file(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.filename is None and exc.errno:   # a full disk: name the file
            raise OSError(exc.errno, exc.strerror, given) from None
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
