"""Reading user files: what kind of file a path is, and its bytes with one-line errors."""

import os
import stat

from femnet.errors import FemnetError


def special_file_kind(path):
    """``"FIFO"``, ``"device"``, ``"socket"`` ... for an existing path that is not a
    regular file or a directory (symlinks followed), else None."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    return ("FIFO" if stat.S_ISFIFO(mode) else "socket" if stat.S_ISSOCK(mode)
            else "device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "special file")


def read_bytes(path):
    """The whole content of the input file ``path``.

    A pipe (FIFO, e.g. a shell's ``<(...)``) is read to its end; a device is
    refused (``/dev/zero`` would never end), as are directories and missing
    or unreadable files, each with one :class:`FemnetError` line naming the path.
    """
    if special_file_kind(path) in ("device", "socket", "special file"):
        raise FemnetError(f"{path}: is a {special_file_kind(path)}, not a file to read")
    try:
        with open(path, "rb") as fh:
            return fh.read()
    except FileNotFoundError:
        raise FemnetError(f"{path}: no such file") from None
    except OSError as exc:
        raise FemnetError(f"{path}: cannot read ({exc.strerror or type(exc).__name__})") from None
