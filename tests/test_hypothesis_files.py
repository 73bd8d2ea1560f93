"""Property-based tests of the file inputs (issue 22): fibre tables, fibre
geometry with coincidences, problem JSON, output paths.

* a fibre table reads to the same fibres in any encoding, separator, with or
  without a header or byte-order mark;
* random fibres drawn from a small pool of points (shared endpoints, three or
  more fibres through one point, fibres ending on others, duplicates) either
  build a problem that the problem-file reader accepts (no zero-length
  segment, no two nodes of different fibres at one point) or are refused
  with one line;
* random CT-FIRE contents (any dtype, shape, NaN, complex) read to exactly
  the listed vertices or are refused with one line;
* random hostile edits of a problem document load or are refused with a
  one-line :class:`FemnetError`, never another exception;
* an output that names an input or another output is refused, nothing written.
"""

import contextlib
import io
import json
import os

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

from femnet.cli import main  # noqa: E402
from femnet.errors import FemnetError  # noqa: E402
from femnet.io.fibres import read_fibres  # noqa: E402
from femnet.problem.fibres import VERTEX_TOL, problem_from_fibres  # noqa: E402
from femnet.io.problemfile import parse_json, problem_from_dict, problem_to_dict  # noqa: E402

SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                      HealthCheck.function_scoped_fixture],
                derandomize=not os.environ.get("HYPOTHESIS_RANDOM"))
coord = st.floats(-1e6, 1e6, allow_nan=False).map(lambda x: float(np.float64(x)))
ENCODE = {"utf-8": lambda t: t.encode(), "bom": lambda t: b"\xef\xbb\xbf" + t.encode(),
          "utf-16": lambda t: t.encode("utf-16"), "utf-16-le": lambda t: t.encode("utf-16-le"),
          "utf-32": lambda t: t.encode("utf-32"), "latin-1": lambda t: t.encode("latin-1")}


@settings(max_examples=40, **SETTINGS)
@given(lines=st.lists(st.tuples(coord, coord, coord, coord), min_size=1, max_size=6),
       enc=st.sampled_from(sorted(ENCODE)), sep=st.sampled_from([",", ";", "\t", " "]),
       header=st.booleans(), crlf=st.booleans(), labels=st.booleans())
def test_table_reads_the_same_whatever_its_form(tmp_path_factory, lines, enc, sep, header, crlf,
                                                labels):
    path = tmp_path_factory.mktemp("t") / "t.csv"
    if labels:   # polylines labelled with text, the first row data
        rows = [sep.join([f"f\xe9{k}", repr(x), repr(y)]) for k, (x0, y0, x1, y1) in enumerate(lines)
                for x, y in ((x0, y0), (x1, y1))]
        head = sep.join(["fibre", "x", "y"])
    else:
        rows = [sep.join(map(repr, ln)) for ln in lines]
        head = sep.join(["x0", "y0", "x1", "y1"])
    text = ("\r\n" if crlf else "\n").join(([head] if header else []) + rows) + "\n"
    path.write_bytes(ENCODE[enc](text))
    got = read_fibres(path)
    assert len(got) == len(lines)
    assert all(np.array_equal(g, np.reshape(ln, (2, 2))) for g, ln in zip(got, lines))


POOL = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [0.5, 0.5], [2, 0.5], [0.25, 0.75]], float)


@st.composite
def pooled_fibres(draw):
    """Fibres through a few common points: straight lines through a pool point at
    any angle (three or more through one point), fibres ending on one, fibres
    joining two (shared endpoints), maybe one listed twice."""
    n = draw(st.integers(2, 8))
    angles = draw(st.lists(st.integers(0, 23), min_size=n, max_size=n, unique=True))
    out = []
    for k in range(n):
        c = POOL[draw(st.integers(0, len(POOL) - 1))]
        kind = draw(st.sampled_from(["through", "ends_on", "joins"]))
        if kind == "joins":
            d = POOL[draw(st.integers(0, len(POOL) - 1))]
            if np.array_equal(c, d):
                continue
            out.append(np.array([c, d]))
            continue
        ang = np.pi * (angles[k] + 0.37) / 24          # distinct directions
        t = np.array([np.cos(ang), np.sin(ang)])
        lo = 0.0 if kind == "ends_on" else draw(st.floats(0.2, 1.0))
        out.append(np.array([c - lo * t, c + draw(st.floats(0.2, 1.0)) * t]))
    if out and draw(st.booleans()):          # maybe one fibre listed twice, maybe reversed
        f = out[draw(st.integers(0, len(out) - 1))]
        out.append(f[::-1] if draw(st.booleans()) else f.copy())
    return out, draw(st.sampled_from([None, [5.0, 5.0]])), draw(st.booleans())


@settings(max_examples=120, **SETTINGS)
@given(case=pooled_fibres())
def test_coincident_fibres_give_a_problem_the_reader_accepts_or_one_line(case):
    fibres, box, keep = case
    hypothesis.assume(fibres)
    try:
        p = problem_from_fibres(fibres, box=box, kappa=1e-3, keep_ends=keep)
    except FemnetError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    tol = VERTEX_TOL * np.median(np.concatenate([np.hypot(*np.diff(f, axis=0).T) for f in fibres]))
    assert p.segment_lengths().min() > tol
    # no two nodes of different fibres at one point
    from scipy.spatial import cKDTree
    for i, j in cKDTree(p.points).query_pairs(tol):
        fi = set(p.filament[(p.segments == i).any(axis=1)])
        fj = set(p.filament[(p.segments == j).any(axis=1)])
        assert fi == fj and len(fi) == 1, (i, j, fi, fj)
    # femnet problem writes what femnet solve reads
    q = problem_from_dict(json.loads(json.dumps(problem_to_dict(p))))
    assert q.n_segments == p.n_segments


MAT_ARRAY = st.sampled_from([np.float64, np.int32, np.complex128, np.uint8, np.bool_]).flatmap(
    lambda dt: hnp.arrays(dt, hnp.array_shapes(min_dims=1, max_dims=3, max_side=5),
                          elements=None if dt is np.bool_ else
                          hnp.from_dtype(np.dtype(dt), allow_nan=True, allow_infinity=True)
                          if np.dtype(dt).kind in "fc" else None))


@settings(max_examples=60, **SETTINGS)
@given(Xa=st.one_of(MAT_ARRAY, st.text(max_size=5)),
       vs=st.lists(st.one_of(MAT_ARRAY, st.lists(st.floats(-2, 8), max_size=4)), min_size=1,
                   max_size=3))
def test_ctfire_files_read_or_refuse_in_one_line(tmp_path_factory, Xa, vs):
    import scipy.io
    Fa = np.zeros((1, len(vs)), dtype=[("v", object)])
    for i, v in enumerate(vs):
        Fa[0, i]["v"] = np.asarray(v)
    path = tmp_path_factory.mktemp("m") / "ctFIREout_h.mat"
    scipy.io.savemat(path, {"data": {"Xa": Xa, "Fa": Fa}})
    try:
        got = read_fibres(path)
    except FemnetError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    X = np.atleast_2d(np.asarray(Xa, float))
    for g, v in zip(got, vs):    # exactly the listed vertices, in order
        idx = np.asarray(v).ravel()
        assert np.array_equal(idx, np.round(idx)) and np.array_equal(g, X[idx.astype(int) - 1, :2])


LEAF = st.one_of(st.booleans(), st.none(), st.integers(-10 ** 400, 10 ** 400),
                 st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=4),
                 st.lists(st.integers(-3, 3), max_size=3), st.builds(dict))
GOOD = {"femnet_problem": 1, "nodes": [[0, 0], [1, 0], [2, 0], [1, 1]],
        "material": {"mu": 1.0, "kappa": 0.1},
        "fibres": [{"nodes": [0, 1, 2]}, {"nodes": [1, 3], "mu": 2.0}],
        "crosslinks": {"kind": "spring", "k_theta": 0.5, "welded": [1]},
        "supports": [{"node": 0, "fix": ["x", "y", "theta"]}, {"node": 3, "displacement": [0, 0.1]}],
        "loads": [{"node": 2, "force": [0, 1]}, {"node": 1, "fibre": 1, "moment": 0.2}]}


def _leaves(doc, path=()):
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(doc, list):
        for k, v in enumerate(doc):
            yield from _leaves(v, path + (k,))
    yield path


@settings(max_examples=150, **SETTINGS)
@given(data=st.data())
def test_hostile_json_edits_load_or_refuse_in_one_line(data):
    doc = json.loads(json.dumps(GOOD))
    paths = list(_leaves(doc))
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(paths))
        if not path:
            continue
        parent = doc
        try:
            for k in path[:-1]:
                parent = parent[k]
            parent[path[-1]] = data.draw(LEAF)
        except (KeyError, IndexError, TypeError):
            pass   # an earlier edit replaced a parent
    try:                               # the library path: a Python dict, no parser
        problem_from_dict(json.loads(json.dumps(doc)), "d")
    except FemnetError as exc:
        assert str(exc) and "\n" not in str(exc)
    text = json.dumps(doc)
    if data.draw(st.booleans()):      # a duplicated key somewhere
        key = data.draw(st.sampled_from(['"nodes"', '"mu"', '"loads"', '"node"', '"force"']))
        text = text.replace(key + ":", f"{key}: 0, {key}:", 1)
    try:
        problem_from_dict(parse_json(text.encode(), "p.json"), "p.json")
    except FemnetError as exc:
        assert str(exc) and "\n" not in str(exc)


@settings(max_examples=30, **SETTINGS)
@given(case=st.sampled_from(["o=in", "vtu=in", "o=vtu", "o=in-link", "o=in-dotted"]))
def test_output_on_an_input_is_refused(tmp_path_factory, case):
    d = tmp_path_factory.mktemp("o")
    good = d / "p.json"
    good.write_text(json.dumps(GOOD))
    raw = good.read_bytes()
    os.symlink(good, d / "link.json")
    o, vtu = {"o=in": (good, None), "vtu=in": (d / "s.npz", good), "o=vtu": (d / "x", d / "x"),
              "o=in-link": (d / "link.json", None),
              "o=in-dotted": (f"{d}/../{d.name}/p.json", None)}[case]
    argv = ["solve", str(good), "-o", str(o)] + (["--vtu", str(vtu)] if vtu else [])
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        rc = main(argv)
    lines = err.getvalue().strip().splitlines()
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("femnet: error: ")
    assert good.read_bytes() == raw and sorted(os.listdir(d)) == ["link.json", "p.json"]
