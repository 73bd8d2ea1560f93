"""The npz file of ``femnet shear -o FILE.npz``: every network's shear curve and the table.

Keys: ``format`` (``"femnet-shear"``), ``femnet_version``, ``parameters``
(JSON), ``columns`` and ``table`` (the printed table), ``strain`` (K+1,), and
per network the datasets of the HDF5 twin under its names
(:mod:`femnet.nonlinear.shear_store`, docs/nonlinear.md): ``seed``,
``status``, ``reason``, ``iterations``, ``shifted``, ``at_floor``,
``residual_floor``, ``n_dof``, ``n_elements``, ``unresolved``, ``seconds``,
``network_<field>``.  ``seeds`` repeats ``seed``: files written before
``seed``, ``shifted`` and ``residual_floor`` were added have it alone, and
:func:`load_shear` reads them under the new name.
"""

import json

import numpy as np

from femnet import __version__
from femnet.errors import FemnetError
from femnet.io.atomic import atomic_open
from femnet.io.npz import read_arrays

FORMAT = "femnet-shear"


def save_shear(path, parameters, strain, columns, table, per_network):
    """Write ``path`` atomically: ``parameters`` (a JSON dict), the strains, the
    table and its ``columns``, and ``per_network`` (name -> array over the
    networks; text arrays may be object arrays)."""
    arrays = {k: np.asarray(v).astype(str) if np.asarray(v).dtype == object else np.asarray(v)
              for k, v in per_network.items()}
    try:
        with atomic_open(path, "wb") as fh:     # a failed write leaves no partial file
            np.savez_compressed(fh, format=FORMAT, femnet_version=__version__,
                                parameters=json.dumps(parameters), columns=np.array(columns),
                                table=np.asarray(table), strain=np.asarray(strain),
                                seeds=arrays["seed"], **arrays)
    except OSError as exc:
        raise FemnetError(f"cannot write {path}: {exc.strerror}") from None


def load_shear(path):
    """The arrays of a shear npz file (name -> array; ``parameters`` a dict); a
    file with ``seeds`` alone gives it as ``seed`` too."""
    data = dict(read_arrays(path, FORMAT))
    data.setdefault("seed", data.get("seeds"))
    data["parameters"] = json.loads(str(data["parameters"]))
    return data
