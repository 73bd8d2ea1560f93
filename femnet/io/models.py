"""The model a file holds, told by its content: a generated network (npz) or a problem (JSON)."""

import os

from femnet.errors import FemnetError
from femnet.io.inputs import read_bytes
from femnet.io.npz import load_network, network_from_arrays, read_arrays
from femnet.io.problemfile import parse_json, problem_from_dict

#: how every zip archive, and so every npz file, begins
ZIP_MAGIC = b"PK\x03\x04"


def read_model(path):
    """The :class:`~femnet.network.model.Network` of a ``femnet network`` file (npz: a
    zip archive, or a name ending in ``.npz``) or the :class:`~femnet.problem.model.Problem`
    of a problem file (JSON, any name); the file is read once (a pipe works)."""
    path = os.fspath(path)
    if path.lower().endswith(".npz"):
        return load_network(path)
    if os.path.isdir(path):
        raise FemnetError(f"{path}: is a directory, expected a network (.npz) or a problem file (.json)")
    raw = read_bytes(path)
    if raw.startswith(ZIP_MAGIC):
        return network_from_arrays(read_arrays(path, "femnet-network", raw), path)
    return problem_from_dict(parse_json(raw, path), os.path.basename(path))
