"""HDF5 results files: atomic writes with a checksum, and their attributes read back plain.

Every results file of the studies (ensembles, Green's functions, active loads,
shear runs) is written through :func:`atomic_h5`: built in memory, its image
written to ``PATH.tmp``, flushed and moved over ``PATH``, with the attribute
:data:`CHECKSUM` (:func:`file_digest`) that :func:`check_digest` verifies on
open.
"""

import contextlib
import hashlib
import os

import numpy as np

from femnet.errors import FemnetError
from femnet.io.atomic import fsync_file, sibling


@contextlib.contextmanager
def atomic_h5(path):
    """An ``h5py.File`` open for writing that, when the block ends without error,
    is written to ``PATH.tmp``, flushed to disk and moved over ``PATH``
    (:func:`os.replace`): readers and killed runs see the old file or the new.
    A symlink ``PATH`` is followed: its target is replaced, the link stays.

    The file is built in memory (h5py's ``core`` driver) and its image written
    with plain file I/O, so a write that fails (a full disk, a file-size limit)
    is one ``OSError`` -- never HDF5 half-way through its metadata -- and ends
    as ``FemnetError`` naming ``PATH`` and the system's reason, ``PATH.tmp``
    removed and the file as it was kept."""
    import h5py
    real = os.path.realpath(path)
    tmp = sibling(real, ".tmp")
    with h5py.File(tmp, "w", driver="core", backing_store=False) as f:
        yield f
        f.attrs[CHECKSUM] = file_digest(f)
        f.flush()
        image = f.id.get_file_image()
    try:
        with open(tmp, "wb") as fh:
            fh.write(image)
        fsync_file(tmp)
        os.replace(tmp, real)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        kept = "the file as it was is kept" if os.path.exists(real) else "nothing written"
        raise FemnetError(f"{path}: cannot be written ({exc.strerror or exc}); {kept}") from None


#: the attribute of a results file that holds :func:`file_digest`
CHECKSUM = "checksum"


def file_digest(f):
    """``"sha256:<hex>"`` of an open HDF5 file: every attribute (but
    :data:`CHECKSUM`) and every dataset with its attributes, by sorted name,
    each value with its type and shape, as h5py reads them back."""
    import h5py
    h = hashlib.sha256()

    def put(v):
        if isinstance(v, str):
            v = v.encode()
        if isinstance(v, bytes):
            h.update(b"b%d:" % len(v) + v)
            return
        a = np.asarray(v)
        h.update(f"{a.dtype.str}{a.shape}:".encode())
        if a.dtype.kind == "O":
            for x in a.ravel():
                put(x)
        else:
            h.update(np.ascontiguousarray(a).tobytes())

    def attrs(obj, skip=()):
        for k in sorted(obj.attrs):
            if k not in skip:
                put(k)
                put(obj.attrs[k])

    attrs(f, (CHECKSUM,))
    names = []
    f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) else None)
    for name in sorted(names):
        put(name)
        put(f[name][()])
        attrs(f[name])
    return "sha256:" + h.hexdigest()


def check_digest(f, path, kind):
    """Refuse an open results file whose :data:`CHECKSUM` does not match its
    contents (a file without one, written before it existed, passes)."""
    if CHECKSUM in f.attrs and plain(f.attrs[CHECKSUM]) != file_digest(f):
        raise FemnetError(f"{path}: damaged {kind}: its sums or bookkeeping (n_done, ...) were changed "
                          f"since femnet wrote it (checksum mismatch); not used: start another "
                          f"output file or restore a copy")


def plain(v):
    """An attribute as a plain Python value (bytes decoded, numpy scalars unwrapped)."""
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.generic):
        return v.item()
    return v
