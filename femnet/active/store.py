"""The HDF5 file of ``femnet active``: every network's measures, resumable.

The run is :func:`femnet.runs.runner.run_ensemble` with
:func:`~femnet.active.study.active_result` as the per-network function and
:class:`ActiveStore` as the file: process pool or Dask, results added
strictly in network order, atomic rewrites every ``flush_interval`` seconds,
an exclusive lock on ``PATH.lock``; a run killed at any moment resumes from
the last complete prefix to the same bits, and a larger ``n`` extends it.

Layout (docs/active.md has the table): attributes ``format =
"femnet-active"``, ``format_version``, ``parameters`` (JSON, the dict of
:func:`~femnet.active.study.make_active_params`), ``seed_scheme``,
``femnet_version`` / ``femnet_version_last``, ``created``, ``updated``,
``n_done``, ``n_requested``, ``n_ok``, ``failures`` (JSON reason -> count);
datasets ``status`` (n,) (``ok`` or the reason a network is excluded),
``scalars`` (n, NS), ``placement`` (n, K, NP), ``values`` (n, K, S, F, NM)
(kinds x signs x force levels x :data:`~femnet.active.study.VALUE_FIELDS`;
NaN for excluded networks and for the levels a nonlinear path did not reach),
each with its ``fields`` attribute; ``radial`` (n, K, S, F, B) the buckled
segments per radial shell, ``shells`` (n, K, B) all segments per shell,
``levels_done`` (n, K, S) the levels each path reached, ``path_end`` (n, K, S)
why a path ended before the top level ("" where it reached it, or in files written
before the dataset); and ``table`` (the
ensemble means of :func:`summarize`, ``columns`` attribute).  Format 1 files
(the linear runs written before the nonlinear path: 13 measures, no
``radial``, ``shells``, ``levels_done``) read with the new fields NaN (``A_ref
= A``) and every level done.
"""

import json
import os

import numpy as np

from femnet.analysis.active import MEASURES
from femnet.io.hdf5 import atomic_h5
from femnet.runs.store import FAIL_REASONS, LockedFile
from femnet.errors import FemnetError
from femnet.active.study import NONLINEAR, PLACEMENT, SCALARS, SIGNS, VALUE_FIELDS, make_active_params

FORMAT = "femnet-active"
FORMAT_VERSION = 2
SEED_SCHEME = {"disc": "network i: make_disc_network(seed=numpy.random.SeedSequence(seed, "
                       "spawn_key=(i,))) (as femnet ensemble)",
               "periodic": "network i: make_periodic_network(seed=seed + i) (as femnet bulk)"}
LOAD_SCHEME = ("load kind k on network i: place_load(rng=numpy.random.default_rng("
               "numpy.random.SeedSequence(seed, spawn_key=(i, 1, KINDS.index(k)))))")
#: the parameters of a run, in the order of make_active_params
PARAM_KEYS = ("geometry", "L_over_lc", "L", "mu", "R", "box", "stiffness_kind", "stiffness_value",
              "min_segment", "seed", "kinds", "signs", "levels", "place_radius", "span",
              "pair_length", "cell_pairs", "cell_radius", "inclusion_radius", "window", "solver",
              "solve", "path", "error_tol", "segment_elements", "bow", "radial_bins")
#: measures averaged in the table (each with its network-to-network standard error)
AVERAGED = ("A", "dev_ratio", "angle_deg", "decay_exponent", "sfrac")
#: columns of the table (kind and sign by their index in the parameters' lists)
#: averaged over the networks that reached a level of a nonlinear path
LEVEL_AVERAGED = ("A_ref", "n_buckled", "n_over_euler", "max_bow")
COLUMNS = ("kind", "sign", "level", "n", *(x for m in AVERAGED for x in (m, m + "_se")),
           "A_median", "A_ratio", "n_decay", "F_buckle_median", "F_buckle_p01",
           *(x for m in LEVEL_AVERAGED for x in (m, m + "_se")), "error_max")


def summarize(values, params):
    """(rows, len(COLUMNS)) ensemble table of ``values`` (n, K, S, F, NM) of the
    networks that are ok: per kind, sign and level the mean and standard error
    (standard deviation / sqrt(n)) of :data:`AVERAGED` (``decay_exponent``
    over the networks where it exists, ``n_decay``), the median of ``A``,
    ``A_ratio = sum tr D / sum tr P``, and the median and 1st percentile of the
    force at which linear theory puts the first segment at its Euler load,
    ``F_buckle = level * euler_factor`` (in ``kappa / l_c^2``; at a nonlinear
    level, where the current state's most compressed segment would reach it);
    :data:`LEVEL_AVERAGED` likewise and the largest error estimate.  ``n``
    counts the networks at that level: those whose path reached it.
    ``values`` may hold :data:`~femnet.analysis.active.MEASURES` alone (13 fields)."""
    v = values
    idx = {m: i for i, m in enumerate(VALUE_FIELDS)}
    rows = []
    K, S, F = (len(params[k]) for k in ("kinds", "signs", "levels"))
    for k in range(K):
        for s in range(S):
            for f, level in enumerate(params["levels"]):
                x = v[:, k, s, f]
                x = x[np.isfinite(x[:, idx["A"]])]
                row = [k, s, level, len(x)]
                for m in AVERAGED:
                    col = x[:, idx[m]]
                    col = col[np.isfinite(col)]
                    row += [col.mean() if len(col) else np.nan,
                            col.std(ddof=1) / np.sqrt(len(col)) if len(col) > 1 else np.nan]
                trP = x[:, idx["P_xx"]] + x[:, idx["P_yy"]]
                trD = x[:, idx["D_xx"]] + x[:, idx["D_yy"]]
                fb = level * x[:, idx["euler_factor"]]
                row += [np.median(x[:, idx["A"]]) if len(x) else np.nan,
                        trD.sum() / trP.sum() if len(x) else np.nan,
                        int(np.isfinite(x[:, idx["decay_exponent"]]).sum()),
                        np.median(fb) if len(x) else np.nan,
                        np.percentile(fb, 1) if len(x) else np.nan]
                for m in LEVEL_AVERAGED:
                    col = x[:, idx[m]] if x.shape[1] > idx[m] else np.zeros(0)
                    col = col[np.isfinite(col)]
                    row += [col.mean() if len(col) else np.nan,
                            col.std(ddof=1) / np.sqrt(len(col)) if len(col) > 1 else np.nan]
                err = x[:, idx["error"]] if x.shape[1] > idx["error"] else np.zeros(0)
                err = err[np.isfinite(err)]
                row.append(err.max() if len(err) else np.nan)
                rows.append(row)
    return np.array(rows, float).reshape(-1, len(COLUMNS))


class ActiveStore(LockedFile):
    """Every network's measures, in network order, plus the file they are saved to."""

    keys = PARAM_KEYS
    writer = "femnet active run"
    kind = "femnet active file"

    def __init__(self, path, params):
        super().__init__(path)
        self.params = {k: params[k] for k in PARAM_KEYS}
        self.status = []
        self.scalars, self.placement, self.values = [], [], []
        self.radial, self.shells, self.levels_done = [], [], []
        self.path_end = []

    @property
    def shape(self):
        """``(K, S, F)``: kinds, signs, force levels."""
        return tuple(len(self.params[k]) for k in ("kinds", "signs", "levels"))

    @property
    def n_done(self):
        return len(self.status)

    @property
    def n_ok(self):
        return self.status.count("ok")

    @property
    def failures(self):
        return {r: self.status.count(r) for r in FAIL_REASONS}

    def add(self, i, result):
        """Account for network ``i`` (which must be ``n_done``: strict order): the dict
        of :func:`~femnet.active.study.network_measures` or a failure reason (str)."""
        if i != self.n_done:
            raise RuntimeError(f"network {i} added out of order (n_done = {self.n_done})")
        K, S, F = self.shape
        B = self.params["radial_bins"]
        if isinstance(result, str):
            self.status.append(result)
            self.scalars.append(np.full(len(SCALARS), np.nan))
            self.placement.append(np.full((K, len(PLACEMENT)), np.nan))
            self.values.append(np.full((K, S, F, len(VALUE_FIELDS)), np.nan))
            self.radial.append(np.full((K, S, F, B), np.nan))
            self.shells.append(np.full((K, B), np.nan))
            self.levels_done.append(np.zeros((K, S), np.int64))
            self.path_end.append(np.full((K, S), "", dtype=object))
            return
        self.status.append("ok")
        for key in ("scalars", "placement", "values", "radial", "shells", "levels_done", "path_end"):
            getattr(self, key).append(result[key])

    def arrays(self):
        """``{dataset: array}`` as written (``status`` as an object array of str)."""
        K, S, F = self.shape
        B = self.params["radial_bins"]
        n = self.n_done
        return dict(status=np.array(self.status, dtype=object),
                    scalars=np.array(self.scalars, float).reshape(n, len(SCALARS)),
                    placement=np.array(self.placement, float).reshape(n, K, len(PLACEMENT)),
                    values=np.array(self.values, float).reshape(n, K, S, F, len(VALUE_FIELDS)),
                    radial=np.array(self.radial, float).reshape(n, K, S, F, B),
                    shells=np.array(self.shells, float).reshape(n, K, B),
                    levels_done=np.array(self.levels_done, np.int64).reshape(n, K, S),
                    path_end=np.array(self.path_end, dtype=object).reshape(n, K, S))

    def summary(self):
        """:func:`summarize` of the networks done."""
        return summarize(self.arrays()["values"], self.params)

    def save(self):
        """Write everything to ``PATH.tmp`` and atomically replace ``PATH``."""
        import h5py
        with atomic_h5(self.path) as f:
            a = f.attrs
            a["format"] = FORMAT
            a["format_version"] = FORMAT_VERSION
            a["parameters"] = json.dumps(self.params)
            a["seed_scheme"] = SEED_SCHEME[self.params["geometry"]] + "; " + LOAD_SCHEME
            self.write_run_attrs(a)
            a["failures"] = json.dumps(self.failures)
            arr = self.arrays()
            f.create_dataset("status", data=arr["status"].astype(h5py.string_dtype()))
            d = f.create_dataset("path_end", data=arr["path_end"].astype(h5py.string_dtype()))
            d.attrs["axes"] = json.dumps(["network", "kind", "sign"])
            for name, fields in (("scalars", SCALARS), ("placement", PLACEMENT),
                                 ("values", VALUE_FIELDS)):
                d = f.create_dataset(name, data=arr[name])
                d.attrs["fields"] = json.dumps(fields)
            f["values"].attrs["axes"] = json.dumps(["network", "kind", "sign", "level", "measure"])
            for name, axes in (("radial", ["network", "kind", "sign", "level", "shell"]),
                               ("shells", ["network", "kind", "shell"]),
                               ("levels_done", ["network", "kind", "sign"])):
                d = f.create_dataset(name, data=arr[name])
                d.attrs["axes"] = json.dumps(axes)
            d = f.create_dataset("table", data=self.summary())
            d.attrs["columns"] = json.dumps(COLUMNS)

    @classmethod
    def _read(cls, f, path):
        a = f.attrs
        cls.check_format(a, path, FORMAT, FORMAT_VERSION)
        version = int(a["format_version"])
        p = json.loads(a["parameters"])
        try:
            params = make_active_params(
                p["L_over_lc"], p["seed"], R=p["R"], box=p["box"], L=p["L"], mu=p["mu"],
                min_segment=p["min_segment"], kinds=p["kinds"], levels=p["levels"],
                solver=p["solver"], **{p["stiffness_kind"]: p["stiffness_value"]},
                **{k: p[k] for k in ("place_radius", "span", "pair_length", "cell_pairs",
                                     "cell_radius", "inclusion_radius", "window")},
                **{k: p.get(k, NONLINEAR[k]) for k in NONLINEAR})
        except (FemnetError, KeyError, TypeError) as exc:
            raise FemnetError(f"{path}: parameters do not define an active run ({exc})") from None
        if params["signs"] != p["signs"]:
            raise FemnetError(f"{path}: signs {p['signs']} (this femnet runs {list(SIGNS)})")
        s = cls(path, params)
        n = int(a["n_done"])
        status = [str(x) for x in f["status"].asstr()[...]]
        K, S, F = s.shape
        B = params["radial_bins"]
        fields = len(MEASURES) if version == 1 else len(VALUE_FIELDS)
        shapes = dict(scalars=(n, len(SCALARS)), placement=(n, K, len(PLACEMENT)),
                      values=(n, K, S, F, fields), radial=(n, K, S, F, B), shells=(n, K, B),
                      levels_done=(n, K, S))
        keys = list(shapes) if version > 1 else ["scalars", "placement", "values"]
        if any(k not in f for k in keys):
            raise FemnetError(f"{path}: damaged femnet active file (missing datasets)")
        arr = {k: f[k][...] for k in keys}
        # (format 2 files written before it have no path_end: every reason unknown, "")
        arr["path_end"] = f["path_end"].asstr()[...].astype(object) if "path_end" in f else \
            np.full((n, K, S), "", dtype=object)
        shapes["path_end"] = (n, K, S)
        if len(status) != n or any(arr[k].shape != shapes[k] for k in arr) or \
                any(x not in ("ok",) + FAIL_REASONS for x in status):
            raise FemnetError(f"{path}: damaged femnet active file (datasets do not match "
                              f"n_done = {n})")
        if version == 1:                  # the linear runs' file: the new fields as a linear run has them
            v = np.full((n, K, S, F, len(VALUE_FIELDS)), np.nan)
            v[..., :fields] = arr["values"]
            v[..., VALUE_FIELDS.index("A_ref")] = arr["values"][..., MEASURES.index("A")]
            ok = np.array([x == "ok" for x in status], bool)
            arr.update(values=v, radial=np.full(shapes["radial"], np.nan), shells=np.full(shapes["shells"], np.nan),
                       levels_done=np.where(ok[:, None, None], F, 0) * np.ones(shapes["levels_done"], np.int64))
        s.status = status
        for k in arr:
            setattr(s, k, list(arr[k]))
        s.read_run_attrs(a)
        return s

    @classmethod
    def open_or_create(cls, path, params):
        """Resume ``path`` if it exists (its parameters must match), else start it."""
        if not os.path.exists(path):
            return cls(path, params)
        s = cls.load(path)
        for k in PARAM_KEYS:
            if json.dumps(s.params[k]) != json.dumps(params[k]):
                raise FemnetError(f"{path} was made with {k} = {s.params[k]!r}, not {params[k]!r}: "
                                  "use another output file or the original parameters")
        return s


def is_active_file(path):
    """Whether ``path`` is an HDF5 file written by ``femnet active`` (False for
    anything unreadable: the caller's own reader words that error)."""
    try:
        import h5py
        with h5py.File(path, "r") as f:
            fmt = f.attrs.get("format")
    except (OSError, ImportError):
        return False
    return (fmt.decode() if isinstance(fmt, bytes) else fmt) == FORMAT


def run_active(path, n, params, **kw):
    """Run (or resume, or extend) ``n`` networks of an active-load study into ``path``
    (:func:`make_active_params`); keywords as
    :func:`femnet.runs.runner.run_ensemble`.  Returns the
    :class:`ActiveStore`."""
    from femnet.active.study import active_result
    from femnet.runs.runner import run_ensemble
    return run_ensemble(path, n, params, result=active_result, store_type=ActiveStore, **kw)
