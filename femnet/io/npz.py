"""Networks and solutions as plain ``.npz`` files (``numpy.load`` reads them).

Network keys: ``points`` (n, 2) float, ``segments`` (m, 2) int, ``filament``
(m,) int, ``boundary`` (n,) bool, ``filament_angle`` (nf,) float, ``origin``
int, ``origin_filaments`` (2,) int, scalars ``L l_c l_b kappa mu R seed lam
L_over_lc n_contracted min_segment n_redrawn``, plus ``format`` = "femnet-network",
``femnet_version``; periodic networks add ``box`` (2,) and ``shift`` (m, 2).
3D networks add :data:`SCALARS_3D`, ``crosslinks`` (``"hinged"`` or
``"welded"``; files without it: hinged) and :data:`ARRAYS_3D`.

Solution keys (:func:`save_solution`, :func:`solution_shapes`): the
geometry, ``displacement`` (n, dim), ``applied_force`` (n, dim), member
forces, energies and reactions (2D and 3D shapes), ``load``, ``notes`` and
``source`` (JSON text), ``residual``, ``format`` = "femnet-solution",
``format_version`` 2, ``femnet_version``.

Everything is loaded with ``allow_pickle=False``: a file is data, never code.
Loading checks every key before a :class:`Network` is built: present, of the
right shape and dtype, finite, node and filament indices in range, positive
constants; a failure is a :class:`~femnet.errors.FemnetError` naming the key
and what was expected.  Files are written atomically
(:func:`femnet.io.atomic.atomic_open`).
"""

import io
import json
import tokenize
import zipfile
import zlib

import numpy as np

from femnet import __version__
from femnet.errors import FemnetError
from femnet.frame.solution import fields_of
from femnet.io.atomic import atomic_open
from femnet.network.model import Network
from femnet.network.model3d import CROSSLINKS, Network3D

SCALARS = ("L", "l_c", "l_b", "kappa", "mu", "R", "seed", "lam", "L_over_lc",
           "n_contracted", "min_segment", "origin", "n_redrawn")
ARRAYS = ("points", "segments", "filament", "boundary", "filament_angle", "origin_filaments")


#: what a 3D network (:class:`~femnet.network.model3d.Network3D`) adds: scalars, then arrays
SCALARS_3D = ("capture", "spacing", "n_rods", "lattice")
ARRAYS_3D = ("filament_tangent", "end_offset")


def network_arrays(net):
    d = {k: getattr(net, k) for k in ARRAYS}
    d.update({k: np.asarray(getattr(net, k)) for k in SCALARS})
    if net.box is not None:
        d["box"] = net.box
        d["shift"] = net.shift
    if isinstance(net, Network3D):
        d.update({k: np.asarray(getattr(net, k)) for k in SCALARS_3D + ("crosslinks",)})
        d.update({k: getattr(net, k) for k in ARRAYS_3D if getattr(net, k) is not None})
    return d


def save_network(path, net):
    """Write ``net`` to ``path`` (exactly that name) atomically."""
    with atomic_open(path, "wb") as fh:
        np.savez_compressed(fh, format="femnet-network", femnet_version=__version__,
                            **network_arrays(net))


class _Arrays(dict):
    """Every array of an npz file, read eagerly (so a corrupt member fails here)."""

    @property
    def files(self):
        return list(self)


def read_arrays(path, kind, content=None):
    """Every array of the npz file ``path`` whose ``format`` is ``kind`` (refused, naming
    the file, when it is not a readable npz file of that kind); ``content``: the
    file's bytes, already read."""
    try:
        npz = np.load(path if content is None else io.BytesIO(content), allow_pickle=False)
        if not isinstance(npz, np.lib.npyio.NpzFile):
            raise FemnetError(f"{path}: not a {kind} file (a single .npy array)")
        with npz:
            data = _Arrays((k, npz[k]) for k in npz.files)
    except FileNotFoundError:
        raise FemnetError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise FemnetError(f"{path}: is a directory, expected a .npz file") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, zlib.error, SyntaxError,
            tokenize.TokenError) as exc:   # the last two: numpy parsing a corrupted array header
        raise FemnetError(f"{path}: not a readable .npz file ({type(exc).__name__})") from None
    fmt = data.get("format")
    if fmt is None or fmt.dtype.kind != "U" or str(fmt) != kind:
        raise FemnetError(f"{path}: not a {kind} file (key 'format' is not {kind!r})")
    return data


#: scalar keys: (kind, rule); kinds "i" integer, "f" real; rules below
SCALAR_RULES = {"L": "positive", "mu": "positive", "kappa": "positive",
                "l_b": "positive or nan", "l_c": "positive or nan", "lam": "positive or nan",
                "L_over_lc": "positive or nan", "R": "positive or nan",
                "min_segment": "non-negative", "seed": "integer", "n_contracted": "count",
                "n_redrawn": "count", "origin": "integer"}


def _bad(path, key, expected, got):
    return FemnetError(f"{path}: key {key!r}: expected {expected}, got {got}")


def _array(data, key, path, kind, shape):
    """``data[key]`` checked: dtype kind in ``kind`` ("f", "i", "b"), shape (None = any length)."""
    a = data[key]
    names = {"f": "float", "i": "integer", "b": "bool"}
    ok_kind = a.dtype.kind in {"f": "fiu", "i": "iu", "b": "b"}[kind]
    if not ok_kind:
        raise _bad(path, key, f"a {names[kind]} array", f"dtype {a.dtype}")
    want = "(" + ", ".join("n" if d is None else str(d) for d in shape) + ")"
    if a.ndim != len(shape) or any(d is not None and d != s for d, s in zip(shape, a.shape)):
        raise _bad(path, key, f"shape {want}", f"shape {a.shape}")
    if kind == "f":
        a = a.astype(float)
        if not np.isfinite(a).all():
            raise _bad(path, key, "finite values", f"{int((~np.isfinite(a)).sum())} nan/inf")
    elif kind == "i":
        a = a.astype(np.int64)
    return a


def _index(a, key, path, n, what):
    if a.size and (a.min() < 0 or a.max() >= n):
        raise _bad(path, key, f"{what} indices in [0, {n})", f"values in [{a.min()}, {a.max()}]")
    return a


def _scalar(data, key, path):
    a = data[key]
    rule = SCALAR_RULES[key]
    integer = rule in ("integer", "count")
    if a.shape != () or a.dtype.kind not in ("iu" if integer else "iuf"):
        raise _bad(path, key, "an integer" if integer else "a number",
                   f"dtype {a.dtype}, shape {a.shape}")
    v = a.item()
    if integer:
        if rule == "count" and v < 0:
            raise _bad(path, key, "a count >= 0", v)
        return int(v)
    v = float(v)
    ok = {"positive": np.isfinite(v) and v > 0,
          "positive or nan": np.isnan(v) or (np.isfinite(v) and v > 0),
          "non-negative": np.isfinite(v) and v >= 0}[rule]
    if not ok:
        raise _bad(path, key, f"a {rule} number", v)
    return v


def network_from_arrays(data, path="file"):
    """Build a :class:`Network` from npz-like ``data`` after checking every key.

    Raises
    ------
    FemnetError
        naming the first missing or malformed key and what was expected.
    """
    missing = [k for k in ARRAYS + SCALARS if k not in data.files]
    if missing:
        raise FemnetError(f"{path}: missing key{'s' * (len(missing) > 1)} "
                          f"{', '.join(map(repr, missing))}")
    vals = {k: _scalar(data, k, path) for k in SCALARS}
    dim = 3 if data["points"].ndim == 2 and data["points"].shape[1] == 3 else 2
    points = _array(data, "points", path, "f", (None, dim))
    n = len(points)
    segments = _index(_array(data, "segments", path, "i", (None, 2)), "segments", path, n, "node")
    m = len(segments)
    angle = _array(data, "filament_angle", path, "f", (None,))
    nf = len(angle)
    vals.update(points=points, segments=segments, filament_angle=angle,
                filament=_index(_array(data, "filament", path, "i", (m,)), "filament", path,
                                nf, "filament"),
                boundary=_array(data, "boundary", path, "b", (n,)),
                origin_filaments=_array(data, "origin_filaments", path, "i", (2,)))
    if not (vals["origin"] == -1 and (vals["origin_filaments"] == -1).all()):  # -1: no origin
        _index(vals["origin_filaments"], "origin_filaments", path, nf, "filament")
    if not -1 <= vals["origin"] < n:
        raise _bad(path, "origin", f"a node index in [0, {n}) or -1", vals["origin"])
    if m and (segments[:, 0] == segments[:, 1]).any() and "box" not in data.files:
        raise _bad(path, "segments", "two different nodes per segment",
                   "a segment from a node to itself")
    if "box" in data.files:
        vals["box"] = _array(data, "box", path, "f", (dim,))
        if not (vals["box"] > 0).all():
            raise _bad(path, "box", f"{dim} positive sides", vals["box"])
        if "shift" not in data.files:
            raise FemnetError(f"{path}: missing key 'shift' (periodic network with a 'box')")
        vals["shift"] = _array(data, "shift", path, "i", (m, dim))
    elif dim == 3:
        raise _bad(path, "points", "shape (n, 2) for a disc network (3D networks are periodic: "
                   "no 'box')", f"shape {points.shape}")
    elif not np.isfinite(vals["R"]):
        raise _bad(path, "R", "a positive number for a disc network (no 'box')", vals["R"])
    if dim == 3:
        vals.update(_network3d_fields(data, path, nf, m))
    net = (Network3D if dim == 3 else Network)(**vals)
    if m and not (net.segment_lengths() > 0).all():
        raise _bad(path, "segments", "segments of positive length", "a segment of zero length")
    return net


def _network3d_fields(data, path, nf, m):
    """The :data:`SCALARS_3D` and :data:`ARRAYS_3D` of a 3D network file, checked."""
    missing = [k for k in SCALARS_3D + ARRAYS_3D[:1] if k not in data.files]
    if missing:
        raise FemnetError(f"{path}: missing key{'s' * (len(missing) > 1)} "
                          f"{', '.join(map(repr, missing))} (3D network)")
    out = {"filament_tangent": _array(data, "filament_tangent", path, "f", (nf, 3)),
           "end_offset": (_array(data, "end_offset", path, "f", (m, 2, 3))
                          if "end_offset" in data.files else None)}
    norm = np.linalg.norm(out["filament_tangent"], axis=1)
    if nf and not np.all(np.abs(norm - 1) < 1e-9):
        raise _bad(path, "filament_tangent", "unit vectors", f"norms in [{norm.min():g}, {norm.max():g}]")
    for k in ("capture", "spacing"):
        v = data[k]
        if v.shape != () or v.dtype.kind not in "iuf" or not (np.isnan(v) or v > 0):
            raise _bad(path, k, "a positive number or nan", repr(v))
        out[k] = float(v)
    if data["n_rods"].shape != () or data["n_rods"].dtype.kind not in "iu" or data["n_rods"] < 0:
        raise _bad(path, "n_rods", "a count >= 0", repr(data["n_rods"]))
    if data["lattice"].dtype.kind != "U" or str(data["lattice"]) not in ("", "sc", "fcc"):
        raise _bad(path, "lattice", "'', 'sc' or 'fcc'", repr(data["lattice"]))
    out.update(n_rods=int(data["n_rods"]), lattice=str(data["lattice"]))
    if "crosslinks" in data.files:               # files written before it: hinged
        if data["crosslinks"].dtype.kind != "U" or str(data["crosslinks"]) not in CROSSLINKS:
            raise _bad(path, "crosslinks", " or ".join(map(repr, CROSSLINKS)), repr(data["crosslinks"]))
        out["crosslinks"] = str(data["crosslinks"])
    return out


def load_network(path):
    """Read a network written by :func:`save_network`."""
    return network_from_arrays(read_arrays(path, "femnet-network"), path)


def _savez(fh, compress, **arrays):
    """``np.savez`` (default) or ``np.savez_compressed``.  Solutions are written
    plain: zlib took 0.33 s of a 1.4 s R = 5 L ``femnet solve`` for a file 31 %
    smaller (docs/performance.md); ``--compress`` asks for it."""
    (np.savez_compressed if compress else np.savez)(fh, **arrays)


def solution_shapes(dim, n, m, p):
    """Shape of every per-node, per-segment and per-spring array of a solution
    file of dimension ``dim`` (n nodes, m segments, p fibre pairs on springs):
    key -> shape, one per field of :data:`~femnet.frame.solution.FIELDS` that
    exists in ``dim`` dimensions.

    Both: ``displacement``, ``applied_force``, ``reaction`` (n, dim),
    ``axial_force``, ``stretch_energy``, ``bend_energy`` (m,),
    ``midpoint_displacement`` (m, dim), ``spring_energy`` (p,).  2D:
    ``rotation``, ``moment`` (m, 2), ``shear_force`` (m,), ``reaction_moment``
    (n,).  3D: ``rotation``, ``end_force``, ``end_moment`` (m, 2, 3),
    ``torque``, ``twist_energy`` (m,), ``reaction_moment`` (n, 3).
    """
    return {f.name: f.shape(dim, n, m, p) for f in fields_of(dim)}


#: keys of a solution file that every linear solve writes (networks and problem
#: files), 2D and 3D
SOLUTION_KEYS = {dim: tuple(solution_shapes(dim, 0, 0, 0)) for dim in (2, 3)}
#: version of the solution format: 2 is the one format of every solve (issue 20);
#: version 1 files (``femnet-solution`` of networks, ``femnet-problem-solution``) still read
SOLUTION_VERSION = 2


def _source(geo):
    """The ``source`` JSON object: the problem file, or the network's own fields."""
    from femnet.io.problemfile import problem_to_dict
    if isinstance(geo, Network):
        net = {k: np.asarray(getattr(geo, k)).item() for k in SCALARS}
        net.update(filament_angle=geo.filament_angle.tolist(),
                   origin_filaments=np.asarray(geo.origin_filaments).tolist(),
                   boundary=np.asarray(geo.boundary, bool).tolist())
        if isinstance(geo, Network3D):
            net.update({k: np.asarray(getattr(geo, k)).item() for k in SCALARS_3D})
            net.update({k: getattr(geo, k).tolist() for k in ARRAYS_3D
                        if getattr(geo, k) is not None})
        return {"kind": "network", "network": net}
    return {"kind": "problem", "problem": problem_to_dict(geo)}


def save_solution(path, sol, extra=None, compress=False):
    """Write a :class:`~femnet.frame.solution.Solution` of any model (format
    ``femnet-solution``, ``format_version`` 2); ``compress``: zlib (smaller, slower).

    Keys: the geometry (``points`` (n, dim), ``segments`` (m, 2), ``filament``
    (m,), ``fix`` (n, dim + 1); ``box`` (dim,) and ``shift`` (m, dim) when
    periodic), the arrays of :func:`solution_shapes` that the solve computed
    (every one for a linear solve; 3D files hold the 3D keys), ``residual``, ``status``, ``solver``, ``notes`` (JSON
    list), ``load`` (JSON object describing the load) and ``source`` (JSON:
    ``{"kind": "problem", "problem": <the problem file>}`` or ``{"kind":
    "network", "network": <its scalars, filament_angle, origin_filaments,
    boundary>}``), so the solution is reproducible from the file alone.  A
    dipole adds ``dipole_element`` (k,) and ``dipole_d0`` (k, 6): the segments
    whose end is shifted and their imposed end displacements (k, 2 w).  ``extra``: more
    arrays (the nonlinear load path ``path_*``).
    """
    geo = sol.geometry
    arrays = dict(points=geo.points, segments=geo.segments, filament=geo.filament,
                  fix=np.asarray(geo.fix, bool))
    if geo.box is not None:
        arrays.update(box=geo.box, shift=geo.shift)
    for k in SOLUTION_KEYS[geo.points.shape[1]]:
        v = getattr(sol, k)
        if v is not None:
            arrays[k] = v
    if isinstance(sol.load.imposed, dict) and sol.load.imposed:     # the dipole's few elements
        arrays["dipole_element"] = np.fromiter(sol.load.imposed, np.int64)
        arrays["dipole_d0"] = np.array(list(sol.load.imposed.values()))
    with atomic_open(path, "wb") as fh:
        _savez(fh, compress, format="femnet-solution", format_version=SOLUTION_VERSION,
               femnet_version=__version__, residual=sol.residual, status=sol.status,
               solver=sol.info.method, notes=json.dumps(sol.notes),
               load=json.dumps(sol.load.description), source=json.dumps(_source(geo)),
               **arrays, **(extra or {}))


def _json(data, key, path, what):
    try:
        out = json.loads(str(data[key]))
    except ValueError:
        raise _bad(path, key, f"JSON text of {what}", repr(str(data[key])[:40])) from None
    if not isinstance(out, dict if key != "notes" else list):
        raise _bad(path, key, f"a JSON {'list' if key == 'notes' else 'object'}", type(out).__name__)
    return out


def load_solution(path):
    """``(model, dict of solution arrays)`` of a solution file.

    ``model`` the :class:`~femnet.network.model.Network` or
    :class:`~femnet.problem.model.Problem` solved; the dict holds the
    geometry arrays, every array of :func:`solution_shapes` present (float,
    of the shapes of the model's dimension; member forces may be NaN where
    segments were contracted; displacements finite), ``load`` and ``notes``
    decoded from JSON, and the scalars.  Reads format version 2 and the two
    version 1 formats (network solutions, whose ``force`` is returned as
    ``applied_force``, and ``femnet-problem-solution`` files).
    """
    try:
        data = read_arrays(path, "femnet-solution")
    except FemnetError as exc:
        try:
            data = read_arrays(path, "femnet-problem-solution")
        except FemnetError:
            raise exc from None
    version = 1 if "format_version" not in data.files else int(data["format_version"])
    v1_problem = str(data["format"]) == "femnet-problem-solution"
    if version == 1 and not v1_problem:
        model = network_from_arrays(data, path)
        if "force" in data.files:
            data["applied_force"] = data.pop("force")
    else:
        for k in ("points", "segments", "fix", "displacement", "problem" if v1_problem else "source"):
            if k not in data.files:
                raise FemnetError(f"{path}: missing key {k!r}")
        src = ({"kind": "problem", "problem": _json(data, "problem", path, "the problem")}
               if v1_problem else _json(data, "source", path, "the model solved"))
        model = _model(src, data, path)
    out = {k: data[k] for k in data.files if k not in ARRAYS and k not in SCALARS}
    out.update(points=np.asarray(model.points, float), segments=np.asarray(model.segments),
               fix=np.asarray(model.fix, bool))
    n, m = len(model.points), len(model.segments)
    springs = len(data["spring_energy"]) if "spring_energy" in data.files else 0
    for k, shape in solution_shapes(model.points.shape[1], n, m, springs).items():
        if k in data.files:
            a = data[k]
            if a.dtype.kind != "f" or a.shape != shape:
                raise _bad(path, k, f"a float array of shape {shape}", f"{a.dtype} {a.shape}")
            out[k] = a.astype(float)
    if "displacement" not in out:
        raise FemnetError(f"{path}: missing key 'displacement'")
    if not np.isfinite(out["displacement"]).all():
        raise _bad(path, "displacement", "finite values", "nan/inf")
    if "load" in data.files:
        out["load"] = _json(data, "load", path, "the load")
    elif not v1_problem:
        raise FemnetError(f"{path}: missing key 'load'")
    if "notes" in data.files:
        out["notes"] = _json(data, "notes", path, "the notes")
    if v1_problem:
        out["problem"] = _json(data, "problem", path, "the problem")
    return model, out


def _model(src, data, path):
    """The Network or Problem of a version 2 file's ``source`` (or a version 1
    problem solution's ``problem``)."""
    if src.get("kind") == "network" and isinstance(src.get("network"), dict):
        arrays = _Arrays((k, data[k]) for k in ("points", "segments", "filament", "box", "shift")
                         if k in data.files)
        for k, v in src["network"].items():
            arrays[k] = np.asarray(v, dtype=bool if k == "boundary" else None)
        return network_from_arrays(arrays, path)
    if src.get("kind") == "problem" and isinstance(src.get("problem"), dict):
        from femnet.io.problemfile import problem_from_dict
        try:
            return problem_from_dict(src["problem"], str(path))
        except FemnetError as exc:
            raise FemnetError(f"{path}: key 'source': {exc}") from None
    raise _bad(path, "source", "a JSON object {'kind': 'network' | 'problem', ...}",
               repr(str(src)[:40]))
