"""The base of every study's results file: one writer at a time, bookkeeping, checks on open.

A study's store (:class:`LockedFile` subclass) holds its accumulators in
memory, declares its layout in its ``save`` and ``_read``, and is written
atomically (:func:`femnet.io.hdf5.atomic_h5`); the runner
(:func:`femnet.runs.runner.run_ensemble`) locks it, adds results in strict
network order and saves it.
"""

import fcntl
import os
import time

from femnet import __version__
from femnet.errors import FemnetError
from femnet.io.atomic import sibling
from femnet.io.hdf5 import check_digest, plain

#: reasons a network is excluded
FAIL_REASONS = ("generation", "floppy", "ill_conditioned", "solve")


def lock_path(path):
    """The lock file of the results file ``path``: ``PATH.lock`` (shortened where
    that name would be too long, :func:`femnet.io.atomic.sibling`)."""
    return sibling(path, ".lock")


class LockedFile:
    """A results file written by one run at a time: :meth:`lock` / :meth:`unlock`
    an exclusive advisory lock on ``PATH.lock`` (``self.path``)."""

    _lock = None
    #: who holds the lock, for the message of a second run
    writer = "femnet run"
    #: what the file is, for the message of a damaged one
    kind = "femnet results file"

    def __init__(self, path):
        """A new file at ``path``: nothing requested yet, made now by this femnet."""
        self.path = os.fspath(path)
        self.n_requested = 0
        self.created = time.time()
        self.femnet_version = __version__

    def write_run_attrs(self, a):
        """The run's bookkeeping attributes: femnet versions (first and last writer),
        creation and update times, networks done, requested and ok."""
        a["femnet_version"] = self.femnet_version
        a["femnet_version_last"] = __version__
        a["created"] = self.created
        a["updated"] = time.time()
        a["n_done"] = self.n_done
        a["n_requested"] = self.n_requested
        a["n_ok"] = self.n_ok

    def read_run_attrs(self, a):
        """The bookkeeping of :meth:`write_run_attrs` that a resumed run keeps:
        networks requested, creation time, the femnet version that made the file."""
        self.n_requested = int(a["n_requested"])
        self.created = float(a["created"])
        self.femnet_version = str(plain(a["femnet_version"]))

    @classmethod
    def load(cls, path):
        """Read a results file (``cls._read`` checks and loads the open file)."""
        import h5py
        path = os.fspath(path)
        try:
            f = h5py.File(path, "r")
        except FileNotFoundError:
            raise FemnetError(f"no such results file: {path}") from None
        except (OSError, RuntimeError) as exc:
            raise FemnetError(f"{path} is not a readable HDF5 file ({exc})") from None
        with f:
            try:
                check_digest(f, path, cls.kind)
                return cls._read(f, path)
            except (KeyError, TypeError, ValueError, OSError, RuntimeError) as exc:
                # h5py raises these for missing or unreadable members (RuntimeError:
                # HDF5 errors without a Python class, e.g. a corrupted attribute type)
                raise FemnetError(f"{path}: damaged {cls.kind} ({exc})") from None

    @classmethod
    def check_format(cls, attrs, path, fmt, version):
        """Refuse a file whose ``format`` attribute is not ``fmt`` or whose
        ``format_version`` is newer than ``version`` (the message names ``cls.kind``)."""
        if plain(attrs.get("format")) != fmt:
            raise FemnetError(f"{path} is not a {cls.kind}")
        if int(attrs["format_version"]) > version:
            raise FemnetError(f"{path} has format version {attrs['format_version']}, "
                              f"newer than this femnet ({version})")

    def lock(self):
        """Exclusive advisory lock on ``PATH.lock`` (released when the process dies)."""
        fd = os.open(lock_path(self.path), os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise FemnetError(f"{self.path} is being written by another {self.writer}") from None
        self._lock = fd

    def unlock(self):
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None
