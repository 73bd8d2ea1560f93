"""Networks and solutions as plain ``.npz`` files (``numpy.load`` reads them).

Network keys: ``points`` (n, 2) float, ``segments`` (m, 2) int, ``filament``
(m,) int, ``boundary`` (n,) bool, ``filament_angle`` (nf,) float, ``origin``
int, ``origin_filaments`` (2,) int, scalars ``L l_c l_b kappa mu R seed lam
L_over_lc n_contracted min_segment n_redrawn``, plus ``format`` = "femnet-network",
``femnet_version``; periodic networks add ``box`` (2,) and ``shift`` (m, 2).

Solution keys: ``displacement`` (n, 2), ``force`` (n, 2) (zero for a dipole),
``stretch_energy``/``bend_energy`` (m,), ``midpoint_displacement`` (m, 2),
``load`` (JSON text describing the load), ``residual``, ``format`` =
"femnet-solution", ``femnet_version``, plus the network keys.

Everything is loaded with ``allow_pickle=False``: a file is data, never code.
Loading checks every key before a :class:`Network` is built: present, of the
right shape and dtype, finite, node and filament indices in range, positive
constants; a failure is a :class:`~femnet.errors.FemnetError` naming the key
and what was expected.  Files are written atomically
(:func:`femnet.io.atomic.atomic_open`).
"""

import json
import tokenize
import zipfile
import zlib

import numpy as np

from femnet import __version__
from femnet.errors import FemnetError
from femnet.io.atomic import atomic_open
from femnet.network.model import Network

SCALARS = ("L", "l_c", "l_b", "kappa", "mu", "R", "seed", "lam", "L_over_lc",
           "n_contracted", "min_segment", "origin", "n_redrawn")
ARRAYS = ("points", "segments", "filament", "boundary", "filament_angle", "origin_filaments")


def network_arrays(net):
    d = {k: getattr(net, k) for k in ARRAYS}
    d.update({k: np.asarray(getattr(net, k)) for k in SCALARS})
    if net.box is not None:
        d["box"] = net.box
        d["shift"] = net.shift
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


def _open(path, kind):
    try:
        npz = np.load(path, allow_pickle=False)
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
    points = _array(data, "points", path, "f", (None, 2))
    n = len(points)
    segments = _index(_array(data, "segments", path, "i", (None, 2)), "segments", path, n, "node")
    m = len(segments)
    angle = _array(data, "filament_angle", path, "f", (None,))
    nf = len(angle)
    vals.update(points=points, segments=segments, filament_angle=angle,
                filament=_index(_array(data, "filament", path, "i", (m,)), "filament", path,
                                nf, "filament"),
                boundary=_array(data, "boundary", path, "b", (n,)),
                origin_filaments=_index(_array(data, "origin_filaments", path, "i", (2,)),
                                        "origin_filaments", path, nf, "filament"))
    if not -1 <= vals["origin"] < n:
        raise _bad(path, "origin", f"a node index in [0, {n}) or -1", vals["origin"])
    if m and (segments[:, 0] == segments[:, 1]).any() and "box" not in data.files:
        raise _bad(path, "segments", "two different nodes per segment",
                   "a segment from a node to itself")
    if "box" in data.files:
        vals["box"] = _array(data, "box", path, "f", (2,))
        if not (vals["box"] > 0).all():
            raise _bad(path, "box", "two positive sides", vals["box"])
        if "shift" not in data.files:
            raise FemnetError(f"{path}: missing key 'shift' (periodic network with a 'box')")
        vals["shift"] = _array(data, "shift", path, "i", (m, 2))
    elif not np.isfinite(vals["R"]):
        raise _bad(path, "R", "a positive number for a disc network (no 'box')", vals["R"])
    net = Network(**vals)
    if m and not (net.segment_lengths() > 0).all():
        raise _bad(path, "segments", "segments of positive length", "a segment of zero length")
    return net


def load_network(path):
    """Read a network written by :func:`save_network`."""
    return network_from_arrays(_open(path, "femnet-network"), path)


def _savez(fh, compress, **arrays):
    """``np.savez`` (default) or ``np.savez_compressed``.  Solutions are written
    plain: zlib took 0.33 s of a 1.4 s R = 5 L ``femnet solve`` for a file 31 %
    smaller (docs/performance.md); ``--compress`` asks for it."""
    (np.savez_compressed if compress else np.savez)(fh, **arrays)


def save_solution(path, net, sol, midpoint_displacement=None, forces=None, compress=False):
    """Write a network solution; ``forces`` (from
    :func:`femnet.frame.forces.frame_results`) adds rotation, member forces and
    reactions (the keys of :data:`SOLUTION_KEYS`); ``compress``: zlib (smaller, slower)."""
    extra = {}
    if forces is not None:
        extra.update({k: forces[k] for k in ("rotation", "axial_force", "shear_force", "moment",
                                             "reaction")})
        extra["status"] = "ok"
    if midpoint_displacement is not None:
        extra["midpoint_displacement"] = midpoint_displacement
    if sol.stretch_energy is not None:
        extra["stretch_energy"], extra["bend_energy"] = sol.stretch_energy, sol.bend_energy
    with atomic_open(path, "wb") as fh:
        _savez(
            fh, compress, format="femnet-solution", femnet_version=__version__,
            displacement=sol.displacement, force=sol.load.force,
            load=json.dumps(sol.load.description), residual=np.max(sol.info.residual),
            solver=sol.info.method, **extra, **network_arrays(net))


#: solution arrays: key -> (per "node" or "segment", columns or None); required first
SOLUTION_ARRAYS = {"displacement": ("node", 2), "force": ("node", 2),
                   "stretch_energy": ("segment", None), "bend_energy": ("segment", None),
                   "midpoint_displacement": ("segment", 2), "axial_force": ("segment", None),
                   "shear_force": ("segment", None), "rotation": ("segment", 2),
                   "moment": ("segment", 2), "reaction": ("node", 2)}
REQUIRED_SOLUTION = ("displacement", "force", "load")


def load_solution(path):
    """``(network, dict of solution arrays)``; ``load`` is decoded from JSON.

    Every array of :data:`SOLUTION_ARRAYS` present is checked (float, finite,
    one row per node or segment of the network).
    """
    data = _open(path, "femnet-solution")
    net = network_from_arrays(data, path)
    missing = [k for k in REQUIRED_SOLUTION if k not in data.files]
    if missing:
        raise FemnetError(f"{path}: missing key{'s' * (len(missing) > 1)} "
                          f"{', '.join(map(repr, missing))}")
    out = {k: data[k] for k in data.files if k not in ARRAYS and k not in SCALARS}
    for k, (per, cols) in SOLUTION_ARRAYS.items():
        if k in data.files:
            rows = net.n_nodes if per == "node" else net.n_segments
            out[k] = _array(data, k, path, "f", (rows,) if cols is None else (rows, cols))
    try:
        out["load"] = json.loads(str(data["load"]))
    except ValueError:
        raise _bad(path, "load", "JSON text describing the load",
                   repr(str(data["load"])[:40])) from None
    if not isinstance(out["load"], dict):
        raise _bad(path, "load", "a JSON object", type(out["load"]).__name__)
    return net, out


#: keys of a solution file that every solve writes (problem files and networks)
SOLUTION_KEYS = ("displacement", "rotation", "axial_force", "shear_force", "moment",
                 "stretch_energy", "bend_energy", "reaction")


def save_problem_solution(path, sol, extra=None, compress=False):
    """Write a :class:`~femnet.problem.linear.ProblemSolution` (format
    ``femnet-problem-solution``).

    Keys: :data:`SOLUTION_KEYS` plus ``spring_energy`` (s,), ``reaction_moment``
    (n,), ``applied_force`` (n, 2), ``residual``, ``status``, ``solver``,
    ``notes`` (JSON list), the geometry (``points``, ``segments``,
    ``filament``, ``fix``, ``box``/``shift`` when periodic) and ``problem``:
    the whole problem file as JSON text, so the solution is reproducible from
    the file alone.  ``extra``: more arrays (the nonlinear load path ``path_*``).
    """
    import json
    from femnet.io.atomic import atomic_open
    from femnet.problem.jsonio import problem_to_dict
    p = sol.problem
    geo = dict(points=p.points, segments=p.segments, filament=p.filament, fix=p.fix)
    if p.box is not None:
        geo.update(box=p.box, shift=p.shift)
    arrays = {k: getattr(sol, k) for k in SOLUTION_KEYS}
    with atomic_open(path, "wb") as fh:
        _savez(
            fh, compress, format="femnet-problem-solution", femnet_version=__version__,
            spring_energy=sol.spring_energy, reaction_moment=sol.reaction_moment,
            applied_force=sol.applied_force, residual=sol.residual, status="ok",
            solver=sol.info.method, notes=json.dumps(sol.notes),
            problem=json.dumps(problem_to_dict(p)), **arrays, **geo, **(extra or {}))


def load_problem_solution(path):
    """Arrays of a ``femnet-problem-solution`` file, checked key by key.

    Returns a dict with ``points`` (n, 2), ``segments`` (m, 2), ``fix`` (n, 3)
    and the :data:`SOLUTION_KEYS` arrays (member forces may be NaN where
    segments were contracted); ``problem`` decoded from JSON.
    """
    data = _open(path, "femnet-problem-solution")
    for k in ("points", "segments", "fix", "problem", *SOLUTION_KEYS):
        if k not in data.files:
            raise FemnetError(f"{path}: missing key {k!r}")
    out = {"points": _array(data, "points", path, "f", (None, 2)),
           "segments": _array(data, "segments", path, "i", (None, 2)),
           "fix": _array(data, "fix", path, "b", (None, 3))}
    n, m = len(out["points"]), len(out["segments"])
    if m and (out["segments"].min() < 0 or out["segments"].max() >= n):
        raise _bad(path, "segments", f"node indices in 0..{n - 1}", "out of range")
    shapes = {"displacement": (n, 2), "reaction": (n, 2), "rotation": (m, 2), "moment": (m, 2),
              "axial_force": (m,), "shear_force": (m,), "stretch_energy": (m,), "bend_energy": (m,)}
    for k, shape in shapes.items():
        a = data[k]
        if a.dtype.kind != "f" or a.shape != shape:
            raise _bad(path, k, f"a float array of shape {shape}", f"{a.dtype} {a.shape}")
        out[k] = a.astype(float)
    if not np.isfinite(out["displacement"]).all():
        raise _bad(path, "displacement", "finite values", "nan/inf")
    try:
        out["problem"] = json.loads(str(data["problem"]))
    except ValueError:
        raise _bad(path, "problem", "JSON text of the problem", "unreadable text") from None
    return out
