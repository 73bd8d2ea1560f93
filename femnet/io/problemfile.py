"""Problem files: JSON with ``"femnet_problem": 1`` (schema in docs/problems.md).

``"dim": 3`` (absent: 2) makes a 3D problem (docs/3d.md): nodes, shifts,
forces, support displacements and moments are triples, ``box`` has three
sides, ``strain`` is 3 x 3, fibres and ``material`` may give ``kappa_t``
and supports fix ``x``, ``y``, ``z``, ``theta``.

Reading validates everything before any work is done; each failure is one
:class:`~femnet.errors.FemnetError` naming the file, the field and the fibre
or node (``net.json: fibres[3].nodes[2]: node 57 out of range 0..49``).
Writing gives back a file that reads to the same arrays (floats are written
with ``repr`` precision).
"""

import itertools
import json
import math
import os

import numpy as np

from femnet.errors import FemnetError
from femnet.frame.dofs import JOINT_KINDS
from femnet.problem.model import Problem

FORMAT_KEY = "femnet_problem"
VERSION = 1
TOP_KEYS = {FORMAT_KEY, "dim", "nodes", "fibres", "material", "crosslinks", "supports", "loads",
            "box", "strain", "metadata", "comment", "pairs", "cells", "inclusions"}
#: the dofs a support fixes, per dimension: columns of ``Problem.fix``
#: (3D ``theta`` clamps all three rotation components)
AXES = {2: {"x": 0, "y": 1, "theta": 2}, 3: {"x": 0, "y": 1, "z": 2, "theta": 3}}
#: how a message names a list of ``dim`` numbers
VECTOR_NAMES = {2: "a pair [a, b]", 3: "a triple [a, b, c]"}
#: integers above this do not convert to a float
INT_FLOAT_MAX = int(np.finfo(float).max)
#: the largest image shift of a segment, in boxes (a segment spans at most this many)
SHIFT_MAX = 2 ** 31 - 1


def _short(v):
    """``v`` for a message: JSON text cut to 40 characters, a huge integer by its
    size (Python refuses to print integers beyond 4300 digits)."""
    if isinstance(v, int) and not isinstance(v, bool) and abs(v).bit_length() > 80:
        return f"an integer of about 10^{int(abs(v).bit_length() * math.log10(2))}"
    try:
        return json.dumps(v)[:40]
    except (TypeError, ValueError, RecursionError):
        return type(v).__name__


class _Checker:
    """Small helpers that raise one-line errors prefixed with the file name."""

    def __init__(self, source):
        self.source = source

    def fail(self, where, msg):
        raise FemnetError(f"{self.source}: {where}: {msg}")

    def number(self, v, where, positive=False, nonneg=False):
        if isinstance(v, int) and not isinstance(v, bool) and abs(v) > INT_FLOAT_MAX:
            self.fail(where, f"expected a finite number, got {_short(v)} (beyond float range)")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.fail(where, f"expected a finite number, got {_short(v)}")
        if positive and not v > 0:
            self.fail(where, f"must be positive, got {v}")
        if nonneg and v < 0:
            self.fail(where, f"must be >= 0, got {v}")
        return float(v)

    def index(self, v, where, n, what="node"):
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(where, f"expected a {what} index (integer), got {_short(v)}")
        if not 0 <= v < n:
            self.fail(where, f"{what} {_short(v)} out of range 0..{n - 1}")
        return v

    def vector(self, v, where, size=2, integer=None):
        """A list of ``size`` (2 or 3) finite numbers, or with ``integer`` of
        integers of at most that magnitude."""
        if not isinstance(v, list) or len(v) != size:
            self.fail(where, f"expected {VECTOR_NAMES[size]}, got {_short(v)}")
        if integer is not None:
            for k, c in enumerate(v):
                if isinstance(c, bool) or not isinstance(c, int):
                    self.fail(f"{where}[{k}]", f"expected an integer, got {_short(c)}")
                if abs(c) > integer:
                    self.fail(f"{where}[{k}]", f"expected an integer of magnitude at most "
                                               f"{integer}, got {_short(c)}")
            return v
        return [self.number(c, f"{where}[{k}]") for k, c in enumerate(v)]

    def obj(self, v, where, allowed):
        if not isinstance(v, dict):
            self.fail(where, f"expected an object, got {type(v).__name__}")
        extra = set(v) - set(allowed)
        if extra:
            self.fail(where, f"unknown key {sorted(extra)[0]!r} (expected {', '.join(sorted(allowed))})")
        return v

    def list(self, v, where, nonempty=False):
        if not isinstance(v, list):
            self.fail(where, f"expected a list, got {type(v).__name__}")
        if nonempty and not v:
            self.fail(where, "must not be empty")
        return v


def _fast_array(value, shape, dtype, kinds="iuf"):
    """``value`` as an array of ``shape`` when it is clean (finite numbers,
    no booleans), else None so that the caller can name the bad entry."""
    try:
        a = np.array(value)
    except (ValueError, TypeError):
        return None
    if a.dtype.kind not in kinds or a.ndim != len(shape) or (shape[-1] > 0 and a.shape[-1] != shape[-1]):
        return None
    if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
        return None
    flat = itertools.chain.from_iterable(value) if a.ndim == 2 else value
    if bool in set(map(type, flat)):      # numpy takes true as 1 among numbers
        return None
    return a.astype(dtype)


def problem_from_dict(doc, source="problem"):
    """Validate a parsed problem document and build the :class:`Problem`."""
    c = _Checker(source)
    if not isinstance(doc, dict):
        c.fail("top level", "expected a JSON object")
    if FORMAT_KEY not in doc:
        c.fail("top level", f"not a femnet problem file (key {FORMAT_KEY!r} missing)")
    if type(doc[FORMAT_KEY]) is not int or doc[FORMAT_KEY] != VERSION:   # true is no 1
        c.fail(FORMAT_KEY, f"unsupported version {_short(doc[FORMAT_KEY])} "
                           f"(this femnet reads {VERSION})")
    c.obj(doc, "top level", TOP_KEYS)
    for key in ("nodes", "fibres"):
        if key not in doc:
            c.fail("top level", f"missing key {key!r}")
    dim = doc.get("dim", 2)
    if type(dim) is not int or dim not in (2, 3):
        c.fail("dim", f"expected 2 or 3, got {_short(dim)}")
    nodes = c.list(doc["nodes"], "nodes", nonempty=True)
    points = _fast_array(nodes, (-1, dim), float)
    if points is None:    # slow path only to name the bad entry
        points = np.array([c.vector(p, f"nodes[{i}]", dim) for i, p in enumerate(nodes)], float)
    n = len(points)

    mat = c.obj(doc.get("material", {}), "material", MATERIAL_KEYS[dim])
    mu_def = c.number(mat.get("mu", 1.0), "material.mu", positive=True)
    kappa_def = c.number(mat["kappa"], "material.kappa", positive=True) if "kappa" in mat else None
    kt_def = (c.number(mat["kappa_t"], "material.kappa_t", positive=True)
              if "kappa_t" in mat else None)

    box = None
    if "box" in doc:
        box = np.array(c.vector(doc["box"], "box", dim))
        if np.any(box <= 0):
            c.fail("box", f"sides must be positive, got {box.tolist()}")

    fibres = c.list(doc["fibres"], "fibres", nonempty=True)
    fast = _fibres_fast(fibres, n, mu_def, kappa_def, kt_def, box, dim)
    if fast is not None:
        flat, lens, mus, kappas, kts, shifts = fast
        prob = Problem.from_chains(points, flat, lens, mus, kappas, box=box, shift=shifts,
                                   kappa_t=kts)
    else:
        prob = _fibres_checked(c, fibres, points, mu_def, kappa_def, kt_def, box)
    _check_geometry(c, prob)
    _read_crosslinks(c, doc, prob)
    _read_supports_and_loads(c, doc, prob)
    _read_active(c, doc, prob)
    if "strain" in doc:
        if box is None:
            c.fail("strain", "a macroscopic strain needs a periodic 'box'")
        s = doc["strain"]
        if not isinstance(s, list) or len(s) != dim:
            c.fail("strain", "expected [[exx, exy], [eyx, eyy]]" if dim == 2 else
                   "expected [[exx, exy, exz], [eyx, eyy, eyz], [ezx, ezy, ezz]]")
        prob.strain = np.array([c.vector(r, f"strain[{k}]", dim) for k, r in enumerate(s)])
    meta = doc.get("metadata", {})
    prob.metadata = meta if isinstance(meta, dict) else {"metadata": meta}
    return prob


#: keys of a fibre entry and of ``material``, per dimension (``kappa_t``: 3D only)
FIBRE_KEYS = {2: frozenset({"nodes", "mu", "kappa", "shifts", "name"}),
              3: frozenset({"nodes", "mu", "kappa", "kappa_t", "shifts", "name"})}
MATERIAL_KEYS = {2: frozenset({"mu", "kappa"}), 3: frozenset({"mu", "kappa", "kappa_t"})}


def _fibres_fast(fibres, n, mu_def, kappa_def, kt_def, box, dim):
    """Flat arrays of clean fibre entries, or None (then :func:`_fibres_checked`
    walks them one by one to name the bad one).  Bulk numpy checks instead of
    per-fibre ones: a 10^5-segment file reads in a fraction of its solve.
    Returns ``(flat, lens, mu, kappa, kappa_t (nf,) or None, shifts (m, dim)
    or None)``; ``kappa_t`` None when no fibre and no default gives one."""
    flat, lens, mus, kappas, kts, shifts = [], [], [], [], [], []
    keys = FIBRE_KEYS[dim]
    for fib in fibres:
        if type(fib) is not dict or not keys.issuperset(fib):
            return None
        ch = fib.get("nodes")
        if type(ch) is not list or len(ch) < 2:
            return None
        flat += ch
        lens.append(len(ch))
        mus.append(fib.get("mu", mu_def))
        kappas.append(fib.get("kappa", kappa_def))
        kts.append(fib.get("kappa_t", kt_def))
        sh = fib.get("shifts")
        if sh is None:
            if box is not None:
                shifts += [(0,) * dim] * (len(ch) - 1)
        elif box is None or type(sh) is not list or len(sh) != len(ch) - 1:
            return None
        else:
            shifts += sh
    idx = _fast_array(flat, (-1,), np.int64, kinds="iu")
    if idx is None or idx.min() < 0 or idx.max() >= n:
        return None
    mod = [_fast_array(v, (-1,), float, kinds="iuf") for v in (mus, kappas)]
    if any(v is None or np.any(v <= 0) for v in mod):
        return None
    kt = None
    if any(v is not None for v in kts):
        kt = None if None in kts else _fast_array(kts, (-1,), float, kinds="iuf")
        if kt is None or np.any(kt <= 0):
            return None
    sh = None
    if box is not None:
        sh = _fast_array(shifts, (-1, dim), np.int64, kinds="iu")
        if sh is None or (len(sh) and np.abs(sh).max() > SHIFT_MAX):
            return None
    return idx, np.array(lens), mod[0], mod[1], kt, sh


def _fibres_checked(c, fibres, points, mu_def, kappa_def, kt_def, box):
    """Fibre by fibre, naming the first bad entry."""
    n, dim = points.shape
    chains, mus, kappas, kts, shifts = [], [], [], [], []
    for f, fib in enumerate(fibres):
        w = f"fibres[{f}]"
        c.obj(fib, w, FIBRE_KEYS[dim])
        if "nodes" not in fib:
            c.fail(w, "missing key 'nodes'")
        ch = c.list(fib["nodes"], f"{w}.nodes")
        if len(ch) < 2:
            c.fail(f"{w}.nodes", "a fibre needs at least 2 nodes")
        arr = _fast_array(ch, (-1,), np.int64, kinds="iu")
        if arr is None or arr.min() < 0 or arr.max() >= n:
            arr = [c.index(v, f"{w}.nodes[{k}]", n) for k, v in enumerate(ch)]
        ch = arr
        chains.append(ch)
        mus.append(c.number(fib.get("mu", mu_def), f"{w}.mu", positive=True))
        if "kappa" in fib:
            kappas.append(c.number(fib["kappa"], f"{w}.kappa", positive=True))
        elif kappa_def is None:
            c.fail(f"{w}", "no 'kappa' and no default in 'material'")
        else:
            kappas.append(kappa_def)
        kts.append(c.number(fib["kappa_t"], f"{w}.kappa_t", positive=True) if "kappa_t" in fib
                   else kt_def)
        if "shifts" in fib:
            if box is None:
                c.fail(f"{w}.shifts", "shifts need a periodic 'box'")
            sh = c.list(fib["shifts"], f"{w}.shifts")
            if len(sh) != len(ch) - 1:
                c.fail(f"{w}.shifts", f"{len(sh)} shifts for {len(ch) - 1} segments")
            shifts.append([c.vector(s, f"{w}.shifts[{k}]", dim, integer=SHIFT_MAX)
                           for k, s in enumerate(sh)])
        else:
            shifts.append([[0] * dim] * (len(ch) - 1))
    if None in kts and any(v is not None for v in kts):
        f = kts.index(None)
        c.fail(f"fibres[{f}]", "no 'kappa_t' and no default in 'material' (other fibres give one)")
    return Problem.from_fibres(points, chains, mu=np.array(mus), kappa=np.array(kappas), box=box,
                               shifts=shifts if box is not None else None,
                               kappa_t=None if kts[0] is None else np.array(kts))


def _check_geometry(c, prob):
    """Zero-length segments, nodes on no fibre."""
    n = prob.n_nodes
    lengths = prob.segment_lengths()
    if np.any(lengths <= 0):
        s = int(np.argmin(lengths))
        f = int(prob.filament[s])
        k = s - int(prob.fibre_start[f])
        a, b = prob.segments[s]
        c.fail(f"fibres[{f}]", f"segment {k} (nodes {a} -> {b}) has zero length")
    used = np.zeros(n, bool)
    used[prob.segments.ravel()] = True
    if not used.all():
        c.fail("nodes", f"node {int(np.argmin(used))} is on no fibre")


def _read_crosslinks(c, doc, prob):
    n = prob.n_nodes
    cl = c.obj(doc.get("crosslinks", {}), "crosslinks", {"kind", "hinged", "welded", "spring", "k_theta"})
    kind = cl.get("kind", "hinged")
    if not isinstance(kind, str) or kind not in JOINT_KINDS:
        c.fail("crosslinks.kind", f"unknown kind {_short(kind)} (hinged, welded or spring)")
    k_def = None
    if "k_theta" in cl:
        k_def = c.number(cl["k_theta"], "crosslinks.k_theta", nonneg=True)
    if kind == "spring" and k_def is None:
        c.fail("crosslinks", "kind 'spring' needs a default 'k_theta'")
    prob.joint[:] = JOINT_KINDS[kind]
    prob.k_theta[:] = k_def if k_def is not None else 0.0
    seen = {}
    for name in ("hinged", "welded"):
        for k, v in enumerate(c.list(cl.get(name, []), f"crosslinks.{name}")):
            i = c.index(v, f"crosslinks.{name}[{k}]", n)
            if seen.setdefault(i, name) != name:
                c.fail(f"crosslinks.{name}[{k}]", f"node {i} is also listed as {seen[i]}")
            prob.joint[i] = JOINT_KINDS[name]
    for k, v in enumerate(c.list(cl.get("spring", []), "crosslinks.spring")):
        w = f"crosslinks.spring[{k}]"
        if not isinstance(v, list) or len(v) != 2:
            c.fail(w, "expected [node, k_theta]")
        i = c.index(v[0], f"{w}[0]", n)
        if seen.setdefault(i, "spring") != "spring":
            c.fail(w, f"node {i} is also listed as {seen[i]}")
        prob.joint[i] = JOINT_KINDS["spring"]
        prob.k_theta[i] = c.number(v[1], f"{w}[1]", nonneg=True)


def _read_supports_and_loads(c, doc, prob):
    n, dim = prob.n_nodes, prob.dim
    axes = AXES[dim]
    pres_set = np.zeros(n, bool)
    for k, sup in enumerate(c.list(doc.get("supports", []), "supports")):
        w = f"supports[{k}]"
        c.obj(sup, w, {"node", "fix", "displacement"})
        if "node" not in sup:
            c.fail(w, "missing key 'node'")
        i = c.index(sup["node"], f"{w}.node", n)
        if "fix" not in sup and "displacement" not in sup:
            c.fail(w, "needs 'fix' or 'displacement'")
        for j, ax in enumerate(c.list(sup.get("fix", []), f"{w}.fix")):
            if not isinstance(ax, str) or ax not in axes:
                c.fail(f"{w}.fix[{j}]", f"unknown dof {_short(ax)} "
                                        f"({', '.join(list(axes)[:-1])} or theta)")
            prob.fix[i, axes[ax]] = True
        if "displacement" in sup:
            if pres_set[i]:
                c.fail(w, f"node {i} has two prescribed displacements")
            pres_set[i] = True
            prob.prescribed[i] = c.vector(sup["displacement"], f"{w}.displacement", dim)
            prob.fix[i, :dim] = True

    # loads
    mn, mf, mv, dn, df, dv = [], [], [], [], [], []
    for k, ld in enumerate(c.list(doc.get("loads", []), "loads")):
        w = f"loads[{k}]"
        c.obj(ld, w, {"node", "force", "fibre", "moment", "dipole"})
        if "node" not in ld:
            c.fail(w, "missing key 'node'")
        i = c.index(ld["node"], f"{w}.node", n)
        if "force" in ld:
            prob.force[i] += c.vector(ld["force"], f"{w}.force", dim)
        if "moment" in ld and "dipole" in ld:
            c.fail(w, "give 'moment' and 'dipole' as two loads")
        for key, node, fib, val in (("moment", mn, mf, mv), ("dipole", dn, df, dv)):
            if key not in ld:
                continue
            if "fibre" not in ld:
                c.fail(w, f"a {key} needs the 'fibre' it acts on")
            f = c.index(ld["fibre"], f"{w}.fibre", prob.n_fibres, "fibre")
            if i not in set(prob.fibre_nodes(f).tolist()):
                c.fail(w, f"fibre {f} does not pass through node {i}")
            node.append(i); fib.append(f)
            val.append(c.vector(ld[key], f"{w}.{key}", 3) if key == "moment" and dim == 3
                       else c.number(ld[key], f"{w}.{key}"))
        if "fibre" in ld and "moment" not in ld and "dipole" not in ld:
            c.fail(w, "'fibre' given without 'moment' or 'dipole'")
        if "force" not in ld and "moment" not in ld and "dipole" not in ld:
            c.fail(w, "needs 'force', 'moment' or 'dipole'")
    prob.moment_node = np.array(mn, np.int64)
    prob.moment_fibre = np.array(mf, np.int64)
    prob.moment_value = np.array(mv, float).reshape((len(mv),) + (3,) * (dim == 3))
    prob.dipole_node = np.array(dn, np.int64)
    prob.dipole_fibre = np.array(df, np.int64)
    prob.dipole_delta = np.array(dv, float)


def _read_active(c, doc, prob):
    """``pairs``, ``cells`` and ``inclusions`` (:mod:`femnet.problem.active`)."""
    n, dim = prob.n_nodes, prob.dim
    nodes, force = [], []
    for k, pr in enumerate(c.list(doc.get("pairs", []), "pairs")):
        w = f"pairs[{k}]"
        c.obj(pr, w, {"nodes", "force"})
        for key in ("nodes", "force"):
            if key not in pr:
                c.fail(w, f"missing key {key!r}")
        ij = pr["nodes"]
        if not isinstance(ij, list) or len(ij) != 2:
            c.fail(f"{w}.nodes", f"expected a pair [i, j], got {_short(ij)}")
        i, j = (c.index(v, f"{w}.nodes[{e}]", n) for e, v in enumerate(ij))
        if i == j:
            c.fail(f"{w}.nodes", f"both ends are node {i}")
        nodes.append([i, j])
        force.append(c.number(pr["force"], f"{w}.force"))
    prob.pair_nodes = np.array(nodes, np.int64).reshape(-1, 2)
    prob.pair_force = np.array(force, float)
    cells = c.list(doc.get("cells", []), "cells")
    if cells and dim != 2:
        c.fail("cells", "cells are 2D loads")
    rows = []
    for k, ce in enumerate(cells):
        w = f"cells[{k}]"
        c.obj(ce, w, {"centre", "radius", "pairs", "angle", "force"})
        for key in ("centre", "radius", "force"):
            if key not in ce:
                c.fail(w, f"missing key {key!r}")
        pairs = ce.get("pairs", 6)
        if isinstance(pairs, bool) or not isinstance(pairs, int) or not 1 <= pairs <= 10 ** 6:
            c.fail(f"{w}.pairs", f"expected an integer from 1 to 10^6, got {_short(pairs)}")
        rows.append((c.vector(ce["centre"], f"{w}.centre", 2),
                     c.number(ce["radius"], f"{w}.radius", positive=True),
                     c.number(ce.get("angle", 0.0), f"{w}.angle"),
                     c.number(ce["force"], f"{w}.force"), pairs))
    prob.cell_centre = np.array([r[0] for r in rows], float).reshape(-1, 2)
    for key, col, kind in (("cell_radius", 1, float), ("cell_angle", 2, float),
                           ("cell_force", 3, float), ("cell_pairs", 4, np.int64)):
        setattr(prob, key, np.array([r[col] for r in rows], kind))
    rows = []
    for k, inc in enumerate(c.list(doc.get("inclusions", []), "inclusions")):
        w = f"inclusions[{k}]"
        c.obj(inc, w, {"centre", "radius", "force", "contraction"})
        for key in ("centre", "radius"):
            if key not in inc:
                c.fail(w, f"missing key {key!r}")
        if ("force" in inc) == ("contraction" in inc):
            c.fail(w, "needs one of 'force' (a pull on each node) and 'contraction' (an imposed "
                      "strain)")
        key = "force" if "force" in inc else "contraction"
        rows.append((c.vector(inc["centre"], f"{w}.centre", dim),
                     c.number(inc["radius"], f"{w}.radius", positive=True),
                     c.number(inc[key], f"{w}.{key}"), key == "contraction"))
    prob.inclusion_centre = np.array([r[0] for r in rows], float).reshape(-1, dim)
    prob.inclusion_radius = np.array([r[1] for r in rows], float)
    prob.inclusion_value = np.array([r[2] for r in rows], float)
    prob.inclusion_imposed = np.array([r[3] for r in rows], bool)


def _write_active(prob):
    """The ``pairs``, ``cells`` and ``inclusions`` entries of ``prob`` (keys with none omitted)."""
    out = {}
    if len(prob.pair_force):
        out["pairs"] = [{"nodes": [int(i), int(j)], "force": float(f)}
                        for (i, j), f in zip(prob.pair_nodes, prob.pair_force)]
    if len(prob.cell_force):
        out["cells"] = [{"centre": np.asarray(c, float).tolist(), "radius": float(a),
                         "pairs": int(n), "angle": float(t), "force": float(f)}
                        for c, a, n, t, f in zip(prob.cell_centre, prob.cell_radius, prob.cell_pairs,
                                                 prob.cell_angle, prob.cell_force)]
    if len(prob.inclusion_radius):
        out["inclusions"] = [{"centre": np.asarray(c, float).tolist(), "radius": float(a),
                              ("contraction" if imp else "force"): float(v)}
                             for c, a, v, imp in zip(prob.inclusion_centre, prob.inclusion_radius,
                                                     prob.inclusion_value, prob.inclusion_imposed)]
    return out


def read_problem(path):
    """Read a ``.json`` problem file."""
    path = os.fspath(path)
    from femnet.io.inputs import read_bytes
    return problem_from_dict(parse_json(read_bytes(path), path), os.path.basename(path))


class _BadNumber(Exception):
    pass


def _strict_object(pairs):
    d = dict(pairs)
    if len(d) != len(pairs):
        seen = set()
        dup = next(k for k, _ in pairs if k in seen or seen.add(k))
        raise _BadNumber(f"key {dup!r} appears twice in one object")
    return d


def _strict_int(text):
    # beyond float range no femnet number fits (and beyond 4300 digits int() refuses)
    if len(text.lstrip("-")) > 308:
        raise _BadNumber(f"an integer of {len(text.lstrip('-'))} digits (beyond float range)")
    return int(text)


def parse_json(raw, path):
    """The JSON document in ``raw`` (bytes), strictly: UTF-8 (a byte-order mark
    allowed), no key twice in one object (JSON parsers keep the last one
    silently), no integer beyond float range; ``NaN``/``Infinity`` read as
    non-finite floats that the field checks then refuse by name."""
    try:
        return json.loads(raw.decode("utf-8-sig"), object_pairs_hook=_strict_object,
                          parse_int=_strict_int, parse_constant=float)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        where = f"line {exc.lineno}" if hasattr(exc, "lineno") else "encoding"
        raise FemnetError(f"{path}: not JSON ({where}: {getattr(exc, 'msg', 'not UTF-8')})") from None
    except _BadNumber as exc:
        raise FemnetError(f"{path}: {exc}") from None
    except RecursionError:
        raise FemnetError(f"{path}: not JSON (nested too deeply)") from None


def _kind_name(code):
    return {v: k for k, v in JOINT_KINDS.items()}[int(code)]


def problem_to_dict(prob):
    """The JSON document of ``prob`` (inverse of :func:`problem_from_dict`)."""
    from femnet.problem.model import crosslink_nodes
    dim = prob.dim
    doc = {FORMAT_KEY: VERSION, **({"dim": 3} if dim == 3 else {}), "nodes": prob.points.tolist()}
    mu0 = float(np.median(prob.fibre_mu)) if prob.n_fibres else 1.0
    ka0 = float(np.median(prob.fibre_kappa)) if prob.n_fibres else 1.0
    doc["material"] = {"mu": mu0, "kappa": ka0}
    kt = prob.fibre_kappa_t if dim == 3 else None
    if kt is not None:
        kt0 = float(np.median(kt))
        doc["material"]["kappa_t"] = kt0
    fibres = []
    for f in range(prob.n_fibres):
        d = {"nodes": prob.fibre_nodes(f).tolist()}
        if prob.fibre_mu[f] != mu0:
            d["mu"] = float(prob.fibre_mu[f])
        if prob.fibre_kappa[f] != ka0:
            d["kappa"] = float(prob.fibre_kappa[f])
        if kt is not None and kt[f] != kt0:
            d["kappa_t"] = float(kt[f])
        if prob.box is not None:
            sh = prob.shift[prob.fibre_start[f]:prob.fibre_start[f + 1]]
            if sh.any():
                d["shifts"] = sh.tolist()
        fibres.append(d)
    doc["fibres"] = fibres
    xl = np.nonzero(crosslink_nodes(prob))[0]
    codes = prob.joint[xl]
    kind = _kind_name(np.bincount(codes, minlength=3).argmax()) if len(xl) else "hinged"
    cl = {"kind": kind}
    if kind == "spring":
        cl["k_theta"] = float(np.median(prob.k_theta[xl[codes == JOINT_KINDS["spring"]]]))
    for name in ("hinged", "welded"):
        sel = xl[(codes == JOINT_KINDS[name]) & (name != kind)]
        if len(sel):
            cl[name] = sel.tolist()
    sp_nodes = xl[codes == JOINT_KINDS["spring"]]
    explicit = sp_nodes if kind != "spring" else sp_nodes[prob.k_theta[sp_nodes] != cl["k_theta"]]
    if len(explicit):
        cl["spring"] = [[int(i), float(prob.k_theta[i])] for i in explicit]
    doc["crosslinks"] = cl
    sups = []
    for i in np.nonzero(prob.fix.any(axis=1) | np.any(prob.prescribed != 0, axis=1))[0]:
        s = {"node": int(i)}
        fixed = [a for a, j in AXES[dim].items() if prob.fix[i, j]]
        if np.any(prob.prescribed[i] != 0):
            s["displacement"] = prob.prescribed[i].tolist()
            fixed = [a for a in fixed if a == "theta"]
        if fixed:
            s["fix"] = fixed
        sups.append(s)
    doc["supports"] = sups
    loads = [{"node": int(i), "force": prob.force[i].tolist()}
             for i in np.nonzero(np.any(prob.force != 0, axis=1))[0]]
    loads += [{"node": int(i), "fibre": int(f), "moment": v.tolist() if dim == 3 else float(v)}
              for i, f, v in zip(prob.moment_node, prob.moment_fibre, prob.moment_value)]
    loads += [{"node": int(i), "fibre": int(f), "dipole": float(v)}
              for i, f, v in zip(prob.dipole_node, prob.dipole_fibre, prob.dipole_delta)]
    doc["loads"] = loads
    doc.update(_write_active(prob))
    if prob.box is not None:
        doc["box"] = prob.box.tolist()
    if prob.strain is not None:
        doc["strain"] = np.asarray(prob.strain).tolist()
    if prob.metadata:
        doc["metadata"] = prob.metadata
    return doc


def write_problem(path, prob):
    """Write ``prob`` as a problem file (atomically: temporary name, then rename)."""
    from femnet import __version__
    doc = problem_to_dict(prob)
    doc.setdefault("metadata", {})
    doc["metadata"] = dict(doc["metadata"], femnet_version=__version__)
    from femnet.io.atomic import atomic_open
    with atomic_open(path, "w") as fh:
        json.dump(doc, fh, separators=(",", ":"))
