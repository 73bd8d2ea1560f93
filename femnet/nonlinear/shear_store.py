"""The HDF5 file of ``femnet shear -o run.h5``: every network's shear curve, resumable.

The run is :func:`femnet.runs.runner.run_ensemble` with
:func:`shear_result` as the per-network function and :class:`ShearStore` as
the file: process pool or Dask, results added strictly in network order,
atomic rewrites every ``flush_interval`` seconds, an exclusive lock on
``PATH.lock``, a progress bar; a run killed at any moment resumes from the
last complete prefix to the same bits (network ``i`` depends on the
parameters and ``i`` alone: seed ``seed + i``, as ``femnet bulk``).
Running again with a larger ``n`` extends the file.

Layout (docs/nonlinear.md, "femnet shear -o run.h5", has the table):
attributes ``format = "femnet-shear"``, ``format_version``, ``parameters``
(JSON, the keys of the npz file's), ``keywords`` (JSON: the
:func:`~femnet.nonlinear.shear.shear_run` keywords, forwarded as given),
``femnet_version`` / ``femnet_version_last``, ``seed_scheme``, ``n_done``,
``n_requested``, ``n_ok``, ``status_counts``; datasets ``strain``, per
network ``seed``, ``status``, ``reason``, ``iterations``, ``shifted``,
``at_floor``, ``residual_floor``, ``n_dof``, ``n_elements``, ``unresolved``,
``seconds`` and ``network_<field>`` for every field of
:func:`~femnet.nonlinear.shear.fields` (3D runs, keyword ``dim = 3`` or a
``lattice``, add the three normal stresses and the buckled-segment count), and
the ensemble ``table`` (means and standard errors of the networks with a
complete curve, :func:`~femnet.nonlinear.shear.summarize`).
"""

import json
import os
import time

import numpy as np

from femnet import __version__
from femnet.io.hdf5 import atomic_h5
from femnet.runs.store import LockedFile
from femnet.errors import FemnetError
from femnet.nonlinear.segments import TENSION_TOL
from femnet.nonlinear.shear import ERROR_TOL, ShearResult, columns, fields, shear_run, summarize

FORMAT = "femnet-shear"
FORMAT_VERSION = 1
SEED_SCHEME = "network i: make_periodic_network(seed=seed + i) (as femnet bulk)"
#: the parameters of a run (``keywords``: of shear_run; ``grid``: how ``strains`` was made)
PARAM_KEYS = ("L_over_lc", "box", "seed", "strains", "keywords", "grid")
#: ``shear_run`` keywords added after files were written without them: ``key -> (the
#: value such a file was made with, the value a new file gets)``.  A caller that leaves one
#: out resumes a file with the file's value and starts a new file with the new one
#: (recorded), so no run mixes two rules.  Those of :data:`AUTO_ONLY` apply to ``auto``
#: runs only.
LATER_KEYWORDS = {"tension_tol": (0.0, TENSION_TOL), "error_tol": (0.0, ERROR_TOL), "onset": (False, True)}
AUTO_ONLY = ("tension_tol", "error_tol")
#: per-network datasets besides the curves
PER_NETWORK = ("seed", "status", "reason", "iterations", "shifted", "at_floor", "residual_floor",
               "n_dof", "n_elements", "unresolved", "seconds")


def result_arrays(results, n_strains, names):
    """The per-network datasets of ``results`` (:class:`~femnet.nonlinear.shear.ShearResult`
    over ``n_strains`` strains, ``gamma = 0`` included; ``network_<name>`` for each of
    ``names``): name -> array, those of the HDF5 file and of the npz file
    (:mod:`femnet.io.shear`)."""
    rs, K = results, n_strains
    out = dict(
        seed=np.array([r.seed for r in rs], dtype=np.int64),
        status=np.array([r.status for r in rs], dtype=object),
        reason=np.array([r.reason for r in rs], dtype=object),
        iterations=np.array([r.iterations if r.iterations is not None else np.full(K - 1, -1)
                             for r in rs], dtype=np.int64).reshape(-1, K - 1),
        shifted=np.array([r.shifted for r in rs], dtype=np.int64),
        at_floor=np.array([r.at_floor for r in rs], dtype=np.int64),
        residual_floor=np.array([r.residual_floor for r in rs], dtype=float),
        n_dof=np.array([r.n_dof for r in rs], dtype=np.int64),
        n_elements=np.array([r.n_elements for r in rs], dtype=np.int64),
        unresolved=np.array([r.unresolved for r in rs], dtype=np.int64),
        seconds=np.array([r.seconds for r in rs], dtype=float))
    for k in names:
        out[f"network_{k}"] = np.array([r.values[k] for r in rs], dtype=float).reshape(-1, K)
    return out


def make_shear_params(L_over_lc, box, seed, strains, grid=None, **keywords):
    """Parameters of a shear run: network ``i`` is ``shear_run(L_over_lc, box,
    seed + i, strains, **keywords)``.

    ``grid`` (optional) describes how ``strains`` was made (``strain_max``,
    ``steps``, ...) and is recorded with it.  Every value must be JSON (it
    is stored in the file and compared when a run is resumed).
    """
    strains = np.asarray(strains, dtype=float)
    if strains.ndim != 1 or len(strains) < 2 or strains[0] != 0:
        raise FemnetError("strains must start at 0 and have at least one step")
    seed = int(seed)
    if not 0 <= seed < 2 ** 63:
        raise FemnetError(f"seed must be an integer in [0, 2^63) (got {seed})")
    params = dict(L_over_lc=float(L_over_lc), box=[float(b) for b in np.ravel(box)], seed=seed,
                  strains=[float(g) for g in strains], keywords=dict(keywords), grid=dict(grid or {}))
    for name in ("keywords", "grid"):
        for k, v in params[name].items():
            try:
                json.dumps(v, allow_nan=False)
            except (TypeError, ValueError):
                raise FemnetError(f"{'shear_run keyword' if name == 'keywords' else 'grid entry'} "
                                  f"{k} = {v!r} cannot be recorded in the results file (not JSON)") from None
    return params


def run_dim(keywords):
    """2 or 3: the dimension of the networks of a run's ``shear_run`` keywords."""
    return 3 if keywords.get("lattice") or keywords.get("dim", 2) == 3 else 2


def flat_parameters(params):
    """The parameters as one flat dict (the ``parameters`` of the npz file)."""
    out = {k: params[k] for k in ("L_over_lc", "box", "seed")}
    return {**out, **params["grid"], **params["keywords"]}


def shear_result(params, i):
    """The :class:`~femnet.nonlinear.shear.ShearResult` of network ``i``."""
    return shear_run(params["L_over_lc"], params["box"], params["seed"] + int(i),
                     np.asarray(params["strains"]), **params["keywords"])


class ShearStore(LockedFile):
    """Every network's curve, in network order, plus the file it is saved to."""

    keys = PARAM_KEYS
    writer = "femnet shear run"
    kind = "femnet shear file"

    def __init__(self, path, params):
        self.path = os.fspath(path)
        self.params = {k: params[k] for k in PARAM_KEYS}
        self.strains = np.asarray(params["strains"], dtype=float)
        self.dim = run_dim(self.params["keywords"])
        self.results = []
        self.n_requested = 0
        self.created = time.time()
        self.femnet_version = __version__

    @property
    def n_done(self):
        return len(self.results)

    @property
    def n_ok(self):
        return sum(r.valid for r in self.results)

    def add(self, i, result):
        """Append network ``i``'s :class:`~femnet.nonlinear.shear.ShearResult`
        (``i`` must be ``n_done``: strict order)."""
        if i != self.n_done:
            raise RuntimeError(f"network {i} added out of order (n_done = {self.n_done})")
        self.results.append(result)

    def summary(self):
        """:func:`~femnet.nonlinear.shear.summarize` of the networks done."""
        if not self.results:
            return dict(table=np.column_stack([self.strains, np.full((len(self.strains),
                                                                       len(columns(self.dim)) - 1), np.nan)]),
                        n_valid=0, n_total=0, status={})
        return summarize(self.results)

    def arrays(self):
        """The per-network datasets (name -> array), as written to the file."""
        return result_arrays(self.results, len(self.strains), fields(self.dim))

    # -- files -------------------------------------------------------------
    def save(self):
        """Write everything to ``PATH.tmp`` and atomically replace ``PATH``."""
        import h5py
        summ = self.summary()
        with atomic_h5(self.path) as f:
            a = f.attrs
            a["format"] = FORMAT
            a["format_version"] = FORMAT_VERSION
            flat = flat_parameters(self.params)
            a["parameters"] = json.dumps(flat)
            a["keywords"] = json.dumps(self.params["keywords"])
            a["grid"] = json.dumps(self.params["grid"])
            for k, v in flat.items():            # scalars also as plain attributes
                if isinstance(v, (bool, int, float, str)):
                    a[k] = v
            a["box"] = self.params["box"]
            self.write_run_attrs(a)
            a["status_counts"] = json.dumps(summ["status"])
            a["seed_scheme"] = SEED_SCHEME
            a["fields"] = json.dumps(fields(self.dim))
            f["strain"] = self.strains
            for k, v in self.arrays().items():
                f.create_dataset(k, data=v.astype(h5py.string_dtype()) if v.dtype == object else v)
            d = f.create_dataset("table", data=summ["table"])
            d.attrs["columns"] = json.dumps(columns(self.dim))

    @classmethod
    def _read(cls, f, path):
        a = f.attrs
        fmt = a.get("format")
        if (fmt.decode() if isinstance(fmt, bytes) else fmt) != FORMAT:
            raise FemnetError(f"{path} is not a femnet shear results file")
        if int(a["format_version"]) > FORMAT_VERSION:
            raise FemnetError(f"{path} has format version {a['format_version']}, "
                              f"newer than this femnet ({FORMAT_VERSION})")
        flat = json.loads(a["parameters"])
        strains = f["strain"][...]
        keywords = json.loads(a["keywords"])
        if keywords.get("segment_elements") == "auto":
            keywords = {**{k: old for k, (old, _) in LATER_KEYWORDS.items()}, **keywords}
        s = cls(path, make_shear_params(flat["L_over_lc"], flat["box"], flat["seed"], strains,
                                        json.loads(a["grid"]), **keywords))
        n = int(a["n_done"])
        d = {k: f[k][...] for k in PER_NETWORK if k not in ("status", "reason")}
        d.update({k: f[k].asstr()[...] for k in ("status", "reason")})
        curves = {k: f[f"network_{k}"][...] for k in fields(s.dim)}
        K = len(strains)
        if any(len(v) != n for v in (*d.values(), *curves.values())) \
                or d["iterations"].shape != (n, K - 1) or any(c.shape != (n, K) for c in curves.values()):
            raise FemnetError(f"{path}: damaged femnet shear file (datasets do not match n_done = {n})")
        for i in range(n):
            st = str(d["status"][i])
            s.results.append(ShearResult(
                int(d["seed"][i]), st, strains, {k: curves[k][i] for k in curves},
                d["iterations"][i] if st == "ok" else None, int(d["shifted"][i]), int(d["at_floor"][i]),
                float(d["residual_floor"][i]), int(d["n_dof"][i]), float(d["seconds"][i]),
                str(d["reason"][i]), int(d["n_elements"][i]), int(d["unresolved"][i])))
        s.n_requested = int(a["n_requested"])
        s.created = float(a["created"])
        s.femnet_version = str(a["femnet_version"])
        return s

    @classmethod
    def open_or_create(cls, path, params):
        """Resume ``path`` if it exists (parameters must match), else start it
        (:data:`LATER_KEYWORDS` the caller leaves out: the file's, or the new value)."""
        if not os.path.exists(path):
            return cls(path, _later_keywords(params, None))
        s = cls.load(path)
        params = _later_keywords(params, s.params)
        old, new = flat_parameters(s.params), flat_parameters(params)
        for k in dict.fromkeys([*new, *old]):     # the caller's keys first: a differing option is named
            if json.dumps(old.get(k)) != json.dumps(new.get(k)):
                raise FemnetError(f"{path} was made with {k} = {old.get(k)!r}, not {new.get(k)!r}: "
                                  "use another output file or the original parameters")
        if not np.array_equal(s.strains, np.asarray(params["strains"], dtype=float)):
            raise FemnetError(f"{path} was made with other strain steps: "
                              "use another output file or the original parameters")
        return s


def later_keywords(keywords, file_keywords=None):
    """The ``shear_run`` ``keywords`` of an ``auto`` run with the :data:`LATER_KEYWORDS`
    they leave out filled: from ``file_keywords`` (a file being resumed) or the new
    values (also what the npz file of ``femnet shear -o`` records)."""
    auto = keywords.get("segment_elements", "auto") == "auto"
    src = file_keywords if file_keywords is not None else {k: new for k, (_, new) in LATER_KEYWORDS.items()}
    return {**keywords, **{k: src[k] for k in LATER_KEYWORDS
                           if k not in keywords and k in src and (auto or k not in AUTO_ONLY)}}


def _later_keywords(params, file_params):
    """``params`` with :func:`later_keywords` of its keywords."""
    kw = later_keywords(params["keywords"], None if file_params is None else file_params["keywords"])
    return params if kw == params["keywords"] else {**params, "keywords": kw}


def run_shear(path, n, params, **kw):
    """Run (or resume, or extend) ``n`` networks of a shear run into ``path``
    (:func:`make_shear_params`); keywords as :func:`femnet.runs.runner.run_ensemble`.
    Returns the :class:`ShearStore`."""
    from femnet.runs.runner import run_ensemble
    return run_ensemble(path, n, params, result=shear_result, store_type=ShearStore, **kw)
