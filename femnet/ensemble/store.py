"""The ensemble results file (HDF5, one file per parameter set).

Layout (``docs/ensemble.md`` has the full table):

attributes   ``format = "femnet-ensemble"``, ``format_version``, all
             parameters (:data:`PARAM_KEYS`), derived constants (``l_b``,
             ``lam``, ``l_c_target``, ``mu_aff``), ``femnet_version`` (that made
             the file) and ``femnet_version_last`` (that last wrote it),
             ``n_done`` (networks ``0 .. n_done-1`` are accounted for),
             ``n_requested``, ``n_ok``, ``failures`` (JSON reason -> count) and the
             field names of every dataset.
datasets     ``polar`` (B, nr, nt, NPOLAR), ``energy`` (B, nr, NENERGY),
             ``scalars`` (B, NSCALAR): per-batch sums, network ``i`` in batch
             ``i % B``; ``cart`` (nc, nc, NCART) ensemble sums;
             ``fail_index`` / ``fail_reason`` the excluded networks.
             3D greens files (``problem = "greens3d"``): ``shell``,
             ``energy``, ``scalars`` and, since the azimuthal moments were
             added, ``azimuth`` (B, nr, nt, NAZIMUTH) (:mod:`femnet.ensemble.grid3d`);
             a file without it (written before) reads and resumes without it
             (:data:`OPTIONAL`, ``Store.absent``).

Writes are atomic: the whole file is written to ``PATH.tmp`` and moved over
``PATH`` with :func:`os.replace`, so a kill at any moment leaves either the
previous or the new consistent state, in which the sums and ``n_done``
always describe the same networks.  The attribute ``checksum`` (SHA-256 over
every other attribute and every dataset, :func:`file_digest`) shows it on
open: a file whose sums or bookkeeping were changed since is refused as
damaged; a file written before the checksum existed reads without it.
"""

import json
import os
import time

import numpy as np

from femnet import __version__
from femnet.errors import FemnetError
from femnet.io.hdf5 import atomic_h5, plain
from femnet.runs.store import FAIL_REASONS, LockedFile
from femnet.ensemble.grid import (CART_FIELDS, ENERGY_FIELDS, NCART, NENERGY, NPOLAR,
                                  NSCALAR, POLAR_FIELDS, SCALAR_FIELDS, Grid)
from femnet.network.rods3d import ROD_COUNTS
from femnet.ensemble.grid3d import (AZIMUTH_FIELDS, NAZIMUTH, NSCALAR3, NSHELL, SCALAR_FIELDS3,
                                    SHELL_FIELDS, Grid3D)

FORMAT = "femnet-ensemble"
FORMAT_VERSION = 1
#: parameters that define an ensemble; a resumed run must match them all
PARAM_KEYS = ("L_over_lc", "L", "mu", "R", "stiffness_kind", "stiffness_value",
              "min_segment", "seed", "n_batches", "nr", "nt", "nc", "solver")
#: extra parameters of the other problems run through the same machinery
#: (``problem`` absent: a disc ensemble); see :mod:`femnet.greens`
PROBLEM_KEYS = {"disc": (), "greens": ("problem", "box", "n_sources", "dipole"),
                "greens3d": ("problem", "box", "n_sources", "dipole", "dim", "capture", "rod_count",
                             "factor_scheme")}
#: parameters added after files were written without them: ``key -> (the value
#: such a file was made with, the value a new file gets where the caller
#: leaves it None)``.  On resume the file's value is used (the runner fills
#: the caller's None from the file), so no run mixes two schemes.
LATER_KEYS = {"rod_count": ("uniform", "exact"), "factor_scheme": ("per-stage", "shared")}
#: how a 3D greens network is factored: once for the backbone check, the moduli and the
#: sources (``shared``), or once per stage (``per-stage``, files written before the
#: key); the two give bit-identical results (the same matrix and order: tests/test_greens3d.py)
FACTOR_SCHEMES = LATER_KEYS["factor_scheme"]
#: how network i is generated, per problem (saved in the file)
SEED_SCHEMES = {
    "disc": "network i: numpy.random.SeedSequence(seed, spawn_key=(i,))",
    "greens": "network i: make_periodic_network(seed=seed + i) (as femnet bulk); its sources: "
              "numpy.random.SeedSequence(seed, spawn_key=(i,))",
    "greens3d": "network i: make_rod_network(seed=seed + i, rod_count=rod_count; absent: 'uniform') "
                "(the 3D rods of the bulk moduli), pruned to its "
                "rigid backbone; its sources and perpendicular directions: "
                "numpy.random.SeedSequence(seed, spawn_key=(i,))",
}
#: datasets added to a layout after files were written without them: a file
#: that lacks one reads, and a resumed run keeps it absent (its sums would
#: otherwise cover only the networks added since)
OPTIONAL = ("azimuth",)
DEFAULT_BATCHES = 64


def derived_constants(params):
    """``l_b``, ``lam``, ``l_c_target`` and ``mu_aff`` of a parameter dict."""
    from femnet.analysis.affine import mu_aff
    from femnet.network.density import stiffness
    L = params["L"]
    l_c = L / params["L_over_lc"]
    kw = {params["stiffness_kind"]: params["stiffness_value"]}
    l_b, _, lam = stiffness(l_c, L=L, mu=params["mu"], **kw)
    return dict(l_b=float(l_b), lam=float(lam), l_c_target=float(l_c),
                mu_aff=float(mu_aff(L, l_c, params["mu"])))


def param_keys(params):
    """The keys that define a run: :data:`PARAM_KEYS` plus its problem's extras."""
    problem = params.get("problem") or "disc"
    if problem not in PROBLEM_KEYS:
        raise FemnetError(f"unknown problem {_short(problem)} in results parameters")
    return PARAM_KEYS + PROBLEM_KEYS[problem]


def layout(params):
    """``{dataset: (shape, fields, batched)}`` of a run's accumulators: the disc
    and 2D greens ``polar``, ``energy``, ``scalars`` (per batch) and ``cart``;
    ``problem = "greens3d"`` the :mod:`femnet.ensemble.grid3d` ``shell``,
    ``energy``, ``scalars`` (per batch)."""
    B, nr, nt = (int(params[k]) for k in ("n_batches", "nr", "nt"))
    if (params.get("problem") or "disc") == "greens3d":
        return {"shell": ((B, nr, nt, NSHELL), SHELL_FIELDS, True),
                "energy": ((B, nr, NENERGY), ENERGY_FIELDS, True),
                "scalars": ((B, NSCALAR3), SCALAR_FIELDS3, True),
                "azimuth": ((B, nr, nt, NAZIMUTH), AZIMUTH_FIELDS, True)}
    nc = int(params["nc"])
    return {"polar": ((B, nr, nt, NPOLAR), POLAR_FIELDS, True),
            "energy": ((B, nr, NENERGY), ENERGY_FIELDS, True),
            "scalars": ((B, NSCALAR), SCALAR_FIELDS, True),
            "cart": ((nc, nc, NCART), CART_FIELDS, False)}


class Store(LockedFile):
    """In-memory accumulators plus the file they are saved to (datasets: :func:`layout`)."""

    writer = "femnet ensemble run"
    kind = "femnet ensemble file"

    def __init__(self, path, params):
        self.path = os.fspath(path)
        self.params = dict(params)
        self.keys = param_keys(self.params)
        self.problem = self.params.get("problem") or "disc"
        self.derived = derived_constants(self.params)
        self.grid = Grid3D.of(params) if self.problem == "greens3d" else Grid.of(params)
        self.layout = layout(params)
        for name, (shape, _, _) in self.layout.items():
            setattr(self, name, np.zeros(shape))
        #: :data:`OPTIONAL` datasets this run does not hold (read from a file without them): None here
        self.absent = set()
        self.n_done = 0
        self.n_requested = 0
        self.fail_index = []
        self.fail_reason = []
        self.created = time.time()
        self.femnet_version = __version__

    # -- accumulation ----------------------------------------------------
    def add(self, i, result):
        """Account for network ``i``, which must be ``n_done`` (strict order).

        ``result`` is the dict of :func:`~femnet.ensemble.grid.bin_response`
        or a failure reason (str, one of :data:`FAIL_REASONS`).
        """
        if i != self.n_done:
            raise RuntimeError(f"network {i} added out of order (n_done = {self.n_done})")
        if isinstance(result, str):
            self.fail_index.append(i)
            self.fail_reason.append(FAIL_REASONS.index(result))
        else:
            b = i % int(self.params["n_batches"])
            for name, (_, _, batched) in self.layout.items():
                if name in self.absent:
                    continue
                target = getattr(self, name)
                if batched:
                    target[b] += result[name]
                else:
                    target += result[name]
        self.n_done += 1

    @property
    def failures(self):
        counts = np.bincount(np.asarray(self.fail_reason, dtype=np.int64),
                             minlength=len(FAIL_REASONS))
        return {r: int(c) for r, c in zip(FAIL_REASONS, counts)}

    @property
    def n_ok(self):
        return self.n_done - len(self.fail_index)

    # -- files -------------------------------------------------------------
    def save(self):
        """Write everything to ``PATH.tmp`` and atomically replace ``PATH`` (a
        symlink is followed: its target is replaced, the link stays; :func:`atomic_h5`)."""
        with atomic_h5(self.path) as f:
            a = f.attrs
            a["format"] = FORMAT
            a["format_version"] = FORMAT_VERSION
            for k in self.keys:
                a[k] = self.params[k]
            for k, v in self.derived.items():
                a[k] = v
            self.write_run_attrs(a)
            a["failures"] = json.dumps(self.failures)
            a["fail_reasons"] = json.dumps(FAIL_REASONS)
            a["seed_scheme"] = SEED_SCHEMES[self.problem]
            a["batch_scheme"] = "network i summed into batch i % n_batches, in increasing i"
            for name, (_, fields, _) in self.layout.items():
                if name in self.absent:
                    continue
                d = f.create_dataset(name, data=getattr(self, name))
                d.attrs["fields"] = json.dumps(fields)
            f["r_edges"] = self.grid.r_edges()
            f["fail_index"] = np.asarray(self.fail_index, dtype=np.int64)
            f["fail_reason"] = np.asarray(self.fail_reason, dtype=np.int8)

    @classmethod
    def _read(cls, f, path):
        """Check every attribute and dataset of an open results file, then load it."""
        import h5py
        a = f.attrs
        if plain(a.get("format")) != FORMAT:
            raise FemnetError(f"{path} is not a femnet ensemble file")
        if int(a["format_version"]) > FORMAT_VERSION:
            raise FemnetError(f"{path} has format version {a['format_version']}, "
                              f"newer than this femnet ({FORMAT_VERSION})")
        keys = param_keys({"problem": plain(a.get("problem", "disc"))})
        missing = [k for k in keys + RESULT_ATTRS if k not in a and k not in LATER_KEYS]
        if not missing:
            params = {k: plain(a[k]) if k in a else LATER_KEYS[k][0] for k in keys}
            _check_params(params, path)
            shapes = {k: v[0] for k, v in layout(params).items()}
            absent = {k for k in OPTIONAL if k in shapes and k not in f}
            shapes = {k: v for k, v in shapes.items() if k not in absent}
            missing = [k for k in tuple(shapes) + ("fail_index", "fail_reason")
                       if not isinstance(f.get(k), h5py.Dataset)]
        if missing:
            raise FemnetError(f"{path}: damaged femnet ensemble file, missing {', '.join(missing)}")
        for name, shape in shapes.items():   # before allocating anything of that size
            d = f[name]
            if d.shape != shape or d.dtype.kind != "f":
                raise FemnetError(f"{path}: dataset {name!r}: expected float shape "
                                  f"{shape}, got {d.dtype} {d.shape}")
        try:
            s = cls(path, params)
        except FemnetError as exc:
            raise FemnetError(f"{path}: parameters do not define an ensemble ({exc})") from None
        s.absent = absent
        for name in absent:
            setattr(s, name, None)
        # a greens run without dipole columns (--no-dipole) keeps NaN in their sums
        nan_ok = s.problem in ("greens", "greens3d") and not int(params.get("dipole", 1))
        for name in shapes:
            target = getattr(s, name)
            target[...] = f[name][...]
            bad = np.isinf(target) if nan_ok else ~np.isfinite(target)
            if bad.any():
                raise FemnetError(f"{path}: dataset {name!r} holds nan/inf values")
        s.n_done = int(a["n_done"])
        s.n_requested = int(a["n_requested"])
        s.fail_index = [int(x) for x in f["fail_index"][...]]
        s.fail_reason = [int(x) for x in f["fail_reason"][...]]
        bad_index = len(set(s.fail_index)) != len(s.fail_index) or any(
            not 0 <= i < s.n_done for i in s.fail_index)
        if (s.n_done < 0 or len(s.fail_reason) != len(s.fail_index) or bad_index
                or any(not 0 <= r < len(FAIL_REASONS) for r in s.fail_reason)):
            raise FemnetError(f"{path}: inconsistent n_done / fail_index / fail_reason")
        s.created = float(a["created"])
        s.femnet_version = str(plain(a["femnet_version"]))
        return s

    @classmethod
    def open_or_create(cls, path, params):
        """Resume ``path`` if it exists (parameters must match), else start it."""
        if os.path.exists(path):
            s = cls.load(path)
            if (params.get("problem") or "disc") != s.problem:
                raise FemnetError(f"{path} holds a {s.problem} run, not {params.get('problem') or 'disc'}: "
                                  "use another output file")
            for k in s.keys:
                if params.get(k) is not None and not _same(s.params[k], params[k]):
                    raise FemnetError(
                        f"{path} was made with {k} = {s.params[k]!r}, not {params[k]!r}: "
                        "use another output file or the original parameters")
            return s
        params = dict(params)
        for k, (_, new) in LATER_KEYS.items():
            if k in param_keys(params) and params.get(k) is None:
                params[k] = new
        missing = [k for k in param_keys(params) if params.get(k) is None]
        if missing:
            raise FemnetError(f"cannot create {path}: missing {', '.join(missing)}")
        return cls(path, params)


#: attributes a results file must have besides the parameters (datasets: :func:`layout`)
RESULT_ATTRS = ("n_done", "n_requested", "created", "femnet_version")
#: parameter checks: key -> (type, lower bound or None)
_PARAM_TYPES = {"L_over_lc": (float, 3.0), "L": (float, 0.0), "mu": (float, 0.0),
                "R": (float, 0.0), "stiffness_kind": (str, None),
                "stiffness_value": (float, 0.0), "min_segment": (float, None),
                "seed": (int, None), "n_batches": (int, 2), "nr": (int, 1), "nt": (int, 4),
                "nc": (int, 1), "solver": (str, None)}


def _check_params(params, path):
    """Each parameter of a results file has its type and range (:data:`PARAM_KEYS`)."""
    for k, (kind, lo) in _PARAM_TYPES.items():
        v = params[k]
        if kind is str:
            ok = isinstance(v, str)
        elif kind is int:
            ok = isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= (lo or 0)
        else:
            ok = (isinstance(v, (int, float)) and np.isfinite(v)
                  and (v >= 0 if lo is None else v > lo))
        if not ok:
            raise FemnetError(f"{path}: attribute {k!r}: expected {kind.__name__}"
                              + (f" > {lo:g}" if lo is not None and kind is float else "")
                              + f", got {_short(v)}")
    if "rod_count" in params and params["rod_count"] not in ROD_COUNTS:
        raise FemnetError(f"{path}: attribute 'rod_count': expected one of {ROD_COUNTS}, "
                          f"got {_short(params['rod_count'])}")
    if "factor_scheme" in params and params["factor_scheme"] not in FACTOR_SCHEMES:
        raise FemnetError(f"{path}: attribute 'factor_scheme': expected one of {FACTOR_SCHEMES}, "
                          f"got {_short(params['factor_scheme'])}")
    if params["stiffness_kind"] not in ("lam", "l_b"):
        raise FemnetError(f"{path}: attribute 'stiffness_kind': expected 'lam' or 'l_b', "
                          f"got {params['stiffness_kind']!r}")


def _short(v, limit=60):
    """One-line ``repr`` of a value read from a file (arrays print on several lines)."""
    text = " ".join(repr(v).split())
    return text if len(text) <= limit else text[:limit] + "..."


def _same(a, b):
    if isinstance(a, str) or isinstance(b, str):
        return str(a) == str(b)
    return float(a) == float(b)
