"""Hardening II, files and inputs (issue 22, part A).

Outputs never damage inputs (an output naming an input or another output,
FIFOs, devices, directories and symlink loops are refused; a symlink is
followed); fibre tables keep every row whatever the encoding, separator or
header; coincident points of different fibres give one node; duplicated
fibres, fold-backs and unrepresentable scales are refused; CT-FIRE files and
problem JSON are read strictly.  Each refusal: one line ``femnet: error: ...``,
exit status 2, nothing written.  Commands run in-process.
"""

import importlib.util
import json
import os

import numpy as np
import pytest

from femnet.cli import main
from femnet.errors import FemnetError
from femnet.problem import Problem, solve
from femnet.io.fibres import read_fibres
from femnet.problem.fibres import VERTEX_TOL, problem_from_fibres
from femnet.problem.model import crosslink_nodes
from tests.test_hardening import one_line

A = np.array
#: a diagonal, the other diagonal and a horizontal through (0.5, 0.5), and a vertical at x = 0.25
LINES4 = [A([[0, 0], [1, 1.]]), A([[0, 1], [1, 0.]]), A([[0, .5], [1, .5]]), A([[.25, 0], [.25, 1.]])]
ROWS4 = "".join(",".join(repr(float(c)) for c in ln.ravel()) + "\n" for ln in LINES4)
ROWS3 = "".join(f"{lab},{x!r},{y!r}\n" for lab, ln in zip("abcd", LINES4) for x, y in ln.tolist())
GOOD = {"femnet_problem": 1, "nodes": [[0, 0], [1, 0], [2, 0]], "material": {"mu": 1.0, "kappa": 0.1},
        "fibres": [{"nodes": [0, 1, 2]}], "supports": [{"node": 0, "fix": ["x", "y", "theta"]}],
        "loads": [{"node": 2, "force": [0, 1]}]}


def same_fibres(a, b):
    return len(a) == len(b) and all(np.array_equal(u, v) for u, v in zip(a, b))


def refused(capsys, argv, out_dir, *words):
    """One error line containing ``words``, rc 2, ``out_dir`` left empty."""
    line = one_line(capsys, [str(a) for a in argv])
    for w in words:
        assert w in line, (line, w)
    assert os.listdir(out_dir) == [], os.listdir(out_dir)
    return line


@pytest.fixture
def dirs(tmp_path):
    src, out = tmp_path / "src", tmp_path / "out"
    src.mkdir()
    out.mkdir()
    (src / "f.csv").write_text(ROWS4)
    (src / "good.json").write_text(json.dumps(GOOD))
    return src, out


# -- outputs ----------------------------------------------------------------------------------
def test_output_naming_an_input_is_refused_and_the_input_kept(dirs, capsys):
    src, out = dirs
    csv, good = src / "f.csv", src / "good.json"
    os.symlink(good, out / "link.json")        # an input reached through a symlink ...
    os.link(good, src / "hard.json")           # ... or a hard link
    before = {p: p.read_bytes() for p in (csv, good)}
    for argv, words in [
            (["problem", "--fibres", csv, "-o", csv], ["-o", "is the input --fibres"]),
            (["solve", good, "-o", good], ["-o", "is the input PROBLEM"]),
            (["solve", good, "-o", src / "s.npz", "--vtu", good], ["--vtu", "is the input"]),
            (["solve", src / "hard.json", "-o", f"{src}/./good.json"], ["is the input"]),
            (["solve", good, "-o", src / "x.dat", "--vtu", src / "x.dat"],
             ["--vtu", "is also the output -o"])]:
        line = one_line(capsys, [str(a) for a in argv])
        assert all(w in line for w in words), line
    os.unlink(out / "link.json")
    assert {p: p.read_bytes() for p in (csv, good)} == before
    assert sorted(os.listdir(src)) == ["f.csv", "good.json", "hard.json"]
    # the symlinked input: refused too
    os.symlink(good, src / "link.json")
    one_line(capsys, ["solve", str(src / "link.json"), "-o", str(good)])
    assert good.read_bytes() == before[good]


def test_output_through_a_symlink_is_that_symlink_input(dirs, capsys):
    src, out = dirs
    os.symlink(src / "good.json", out / "o.npz")
    line = one_line(capsys, ["solve", str(src / "good.json"), "-o", str(out / "o.npz")])
    assert "is the input PROBLEM" in line


def test_network_input_and_view_input(dirs, capsys, tmp_path):
    src, out = dirs
    net = src / "net.npz"
    assert main(["network", "--R", "0.4", "--seed", "2", "-o", str(net)]) == 0
    raw = net.read_bytes()
    refused(capsys, ["problem", "--network", net, "-o", net], out, "is the input --network")
    refused(capsys, ["solve", net, "-o", net], out, "is the input PROBLEM")
    if importlib.util.find_spec("pyvista"):
        refused(capsys, ["view", net, "--screenshot", net], out, "--screenshot", "is the input FILE")
    assert net.read_bytes() == raw


@pytest.mark.parametrize("kind", ["fifo", "fifo_link", "device", "directory", "loop", "slash"])
def test_special_outputs_refused(dirs, capsys, kind):
    src, out = dirs
    path = {"device": "/dev/null", "fifo": str(out / "fifo"), "directory": str(out),
            "loop": str(out / "loop"), "fifo_link": str(out / "to_fifo"),
            "slash": str(out / "new") + "/"}[kind]
    if kind.startswith("fifo"):
        os.mkfifo(out / "fifo")
    if kind == "fifo_link":
        os.symlink(out / "fifo", path)
    if kind == "loop":
        os.symlink(out / "loop2", out / "loop")
        os.symlink(out / "loop", out / "loop2")
    before = sorted(os.listdir(out))
    line = one_line(capsys, ["solve", str(src / "good.json"), "-o", path])
    assert {"fifo": "is a FIFO", "fifo_link": "is a FIFO", "device": "is a device",
            "directory": "is a directory", "loop": "loops", "slash": "ends with '/'"}[kind] in line
    assert sorted(os.listdir(out)) == before
    if kind == "device":
        assert os.path.exists("/dev/null") and not os.path.isfile("/dev/null")


def test_atomic_path_refuses_what_is_no_regular_file(tmp_path):
    from femnet.io.atomic import atomic_open
    os.mkfifo(tmp_path / "fifo")
    os.symlink(tmp_path / "fifo", tmp_path / "link")
    for p in (tmp_path / "fifo", tmp_path / "link", tmp_path):
        with pytest.raises(FemnetError, match="not a regular file"):
            with atomic_open(p) as fh:
                fh.write("x")
    assert sorted(os.listdir(tmp_path)) == ["fifo", "link"]


def test_symlinked_output_is_followed_target_replaced_link_kept(dirs, capsys):
    src, out = dirs
    (out / "real").mkdir()
    os.symlink(out / "real" / "sol.npz", out / "sol.npz")        # dangling: creates the target
    for _ in range(2):                                           # then replaces it
        assert main(["solve", str(src / "good.json"), "-o", str(out / "sol.npz")]) == 0
        assert os.path.islink(out / "sol.npz")
        assert sorted(os.listdir(out / "real")) == ["sol.npz"]   # no temporary file left
        with np.load(out / "sol.npz", allow_pickle=False) as d:
            assert str(d["status"]) == "ok"
    capsys.readouterr()


def test_ensemble_results_through_a_symlink(tmp_path, capsys):
    (tmp_path / "real").mkdir()
    os.symlink(tmp_path / "real" / "run.h5", tmp_path / "run.h5")
    argv = ["ensemble", "--R", "0.4", "-n", "2", "--workers", "1", "--radial-bins", "4",
            "--angular-bins", "8", "--cart-bins", "4", "--batches", "2", "-q",
            "-o", str(tmp_path / "run.h5")]
    assert main(argv) == 0
    assert main(argv[:4] + ["3"] + argv[5:]) == 0               # resumed through the link
    from femnet.ensemble.store import Store
    assert os.path.islink(tmp_path / "run.h5") and Store.load(tmp_path / "run.h5").n_done == 3
    assert os.listdir(tmp_path / "real") == ["run.h5"]           # no temporary file left
    capsys.readouterr()


# -- fibre tables: encodings, separators, headers ---------------------------------------------
ENCODINGS = {
    "bom": lambda t: b"\xef\xbb\xbf" + t.encode(),
    "utf16": lambda t: t.encode("utf-16"),
    "utf16le_no_bom": lambda t: t.encode("utf-16-le"),
    "utf32": lambda t: t.encode("utf-32"),
    "crlf": lambda t: t.replace("\n", "\r\n").encode(),
    "semicolon": lambda t: t.replace(",", ";").encode(),
    "tab": lambda t: t.replace(",", "\t").encode(),
    "spaces": lambda t: t.replace(",", "   ").encode(),
    "trailing_commas": lambda t: t.replace("\n", ",,\n").encode(),
}


@pytest.mark.parametrize("header", ["", "x0,y0,x1,y1\n"])
@pytest.mark.parametrize("enc", sorted(ENCODINGS))
def test_straight_table_reads_the_same_in_any_encoding(tmp_path, enc, header):
    p = tmp_path / "t.csv"
    p.write_bytes(ENCODINGS[enc](header + ROWS4))
    assert same_fibres(read_fibres(p), LINES4)


@pytest.mark.parametrize("header", ["", "fibre,x,y\n"])
@pytest.mark.parametrize("enc", ["bom", "utf16", "semicolon", "spaces"])
def test_polyline_table_with_string_labels_keeps_its_first_vertex(tmp_path, enc, header):
    p = tmp_path / "t.csv"
    p.write_bytes(ENCODINGS[enc](header + ROWS3))
    assert same_fibres(read_fibres(p), LINES4)
    ring = "ring,0,0\nring,1,0\nring,1,1\nring,0,1\nring,0,0\nx,-1,0.5\nx,2,0.5\n"
    p.write_bytes(ENCODINGS[enc](header + ring))
    got = read_fibres(p)
    assert len(got[0]) == 5 and problem_from_fibres(got, keep_ends=True).closed[0]


def test_latin1_labels_and_header(tmp_path):
    p = tmp_path / "t.csv"
    p.write_bytes(("fibre,x,y\n" + ROWS3.replace("a,", "\xe9,")).encode("latin-1"))
    assert same_fibres(read_fibres(p), LINES4)


@pytest.mark.parametrize("text,words", [
    ("0,0,1,x\n" + ROWS4, ["line 1", "not a number"]),        # a typo is no header
    ("x0,y0,x1,y1\n", ["only a header"]),
    ("a,b\n" + ROWS4, ["header of 2 columns over data of 4"]),
    (ROWS4 + "x0,y0,x1,y1\n", ["line 5", "not a number"]),
    (ROWS4.replace("0.5", "0_5"), ["line 3", "not a number"]),
    ("0,0,,1\n" + ROWS4, ["line 1", "not a number"]),
    ("a,0,0\nb,0,1\nb,1,0\na,1,1\n", ["contiguous", "fibre a appears twice"]),
    (ROWS4.replace("0.5", "inf", 1), ["line 3", "non-finite"]),
])
def test_bad_tables_one_line(dirs, capsys, text, words):
    src, out = dirs
    (src / "bad.csv").write_text(text)
    refused(capsys, ["problem", "--fibres", src / "bad.csv", "-o", out / "p.json"], out,
            "bad.csv", *words)


def test_binary_table_refused(dirs, capsys):
    src, out = dirs
    (src / "bin.csv").write_bytes(bytes(range(256)) * 4)
    refused(capsys, ["problem", "--fibres", src / "bin.csv", "-o", out / "p.json"], out,
            "not a text table")


# -- fibre tables: crossings, shared points, duplicates ---------------------------------------
def degrees(p):
    return np.bincount(p.segments.ravel(), minlength=p.n_nodes)


def test_three_fibres_through_one_point_one_node_and_the_right_solution():
    a = np.array([0.1, 0.7, 1.3, 2.2, 2.9])          # five fibres through (0.5, 0.5)
    t = np.column_stack([np.cos(a), np.sin(a)])
    half = np.array([0.5, 0.3, 0.45, 0.6, 0.35])
    lines = [np.array([0.5 - h * ti, 0.5 + h * ti]) for h, ti in zip(half, t)]
    p = problem_from_fibres(lines, kappa=1e-2, keep_ends=True)
    assert p.n_nodes == 11 and p.n_segments == 10 and crosslink_nodes(p).sum() == 1
    c = int(np.argmax(degrees(p)))
    assert degrees(p)[c] == 10 and np.allclose(p.points[c], 0.5)
    assert p.metadata["n_coincident_points_merged"] > 0
    # every fibre end clamped, a force on the shared node: each fibre is a clamped-clamped
    # beam of span 2h loaded at mid-span (axial 2 mu / h, transverse 24 kappa / h^3)
    ends = degrees(p) == 1
    p.fix[ends] = True
    F = np.array([0.3, -0.7])
    p.force[c] = F
    n = np.column_stack([-t[:, 1], t[:, 0]])
    K = sum(2 / h * np.outer(ti, ti) + 24e-2 / h ** 3 * np.outer(ni, ni)
            for h, ti, ni in zip(half, t, n))
    np.testing.assert_allclose(solve(p).displacement[c], np.linalg.solve(K, F), rtol=1e-9)


@pytest.mark.parametrize("box", [None, [1.0, 1.0]])
def test_three_fibres_at_a_point_periodic_and_not(box):
    # across the box corner when periodic: minimum image
    lines = [A([[-.1, -.1], [.1, .1]]), A([[-.1, .1], [.1, -.1]]), A([[-.1, 0], [.1, 0.]])]
    p = problem_from_fibres(lines, box=box, keep_ends=True)
    assert p.n_nodes == 7 and p.n_segments == 6 and degrees(p).max() == 6
    assert p.segment_lengths().min() > 0.09


def test_fibre_ending_on_a_crossing_shared_endpoints_and_t_junctions():
    # ends exactly on the crossing of two others: one node of degree 5
    p = problem_from_fibres([A([[0, 0], [1, 1.]]), A([[0, 1], [1, 0.]]), A([[.5, .5], [.5, 2]])],
                            keep_ends=True)
    assert p.n_nodes == 6 and degrees(p).max() == 5 and crosslink_nodes(p).sum() == 1
    # collinear shared endpoint (no crossing to find): one node, a crosslink of 2 fibres
    p = problem_from_fibres([A([[0, 0], [1, 0.]]), A([[1, 0], [2, 0.]])], keep_ends=True)
    assert p.n_nodes == 3 and crosslink_nodes(p).sum() == 1
    # ends on another fibre's interior (1/3 is not exact in binary)
    p = problem_from_fibres([A([[0, 0], [3, 0.]]), A([[1 / 3, 0], [1 / 3, 1.]])], keep_ends=True)
    assert p.n_nodes == 4 and degrees(p).max() == 3 and crosslink_nodes(p).sum() == 1
    # three fibres sharing one endpoint
    p = problem_from_fibres([A([[0, 0], [1, 0.]]), A([[0, 0], [0, 1.]]), A([[0, 0], [-1, -1.]])],
                            keep_ends=True)
    assert p.n_nodes == 4 and degrees(p).max() == 3


def test_pixel_offsets_and_periodic_images():
    # image pixel coordinates far from the origin: the crossings still coincide
    off = np.array([1.234567e6, 7.654321e5])
    p = problem_from_fibres([ln * 37.3 + off for ln in LINES4[:3]], keep_ends=True)
    assert p.n_nodes == 7 and degrees(p).max() == 6
    # a fibre and its image one box along are the same fibre twice
    lines = [A([[.2, .2], [.8, .9]]), A([[.2, .9], [.8, .1]])]
    with pytest.raises(FemnetError, match="fibre 2 lies along fibre 0"):
        problem_from_fibres(lines + [lines[0] + [3.0, 0.0]], box=[3, 3], keep_ends=True)


def test_fibre_through_a_node_twice_is_refused():
    # fibre 0 ends on its own first piece where fibre 1 crosses both
    with pytest.raises(FemnetError, match="fibre 0 passes twice through the point"):
        problem_from_fibres([A([[-1, 0], [1, 0], [1, 1], [0, 0]]), A([[0, -1], [0, 1.]])],
                            keep_ends=True)


@pytest.mark.parametrize("extra,words", [
    ("0.0,0.0,1.0,1.0\n", "fibre on line 1 lies along fibre on line 5 over its whole length"),
    ("1.0,1.0,0.0,0.0\n", "fibre on line 1 lies along fibre on line 5"),  # reversed
    ("0.2,0.2,0.6,0.6\n", "fibre on line 5 lies along fibre on line 1"),  # a piece of one
])
def test_duplicated_fibres_refused(dirs, capsys, extra, words):
    src, out = dirs
    (src / "dup.csv").write_text(ROWS4 + extra)
    refused(capsys, ["problem", "--fibres", src / "dup.csv", "-o", out / "p.json"], out, words)


def test_closed_two_vertex_fibre_and_fold_back_refused(dirs, capsys):
    src, out = dirs
    (src / "c.csv").write_text("r,0,0\nr,1,1\nr,0,0\nx,0,1\nx,1,0\n")
    refused(capsys, ["problem", "--fibres", src / "c.csv", "--keep-ends", "-o", out / "p.json"],
            out, "fibre 'r' doubles back on itself")
    with pytest.raises(FemnetError, match="doubles back"):
        problem_from_fibres([A([[0, 0], [1, 1], [.5, .5]]), A([[0, 1], [1, 0.]])])


def test_partial_overlap_kept_and_said(dirs, capsys):
    src, out = dirs
    (src / "o.csv").write_text("0,0,2,0\n1,0,3,0\n0.5,-1,0.5,1\n2.5,-1,2.5,1\n")
    capsys.readouterr()
    assert main(["problem", "--fibres", str(src / "o.csv"), "--keep-ends",
                 "-o", str(out / "p.json")]) == 0
    assert "1 pairs of fibres run along one another" in capsys.readouterr().out
    assert Problem.read(out / "p.json").n_fibres == 4


def test_merge_is_said_in_the_output(dirs, capsys):
    src, out = dirs
    capsys.readouterr()
    assert main(["problem", "--fibres", str(src / "f.csv"), "--keep-ends",
                 "-o", str(out / "p.json")]) == 0
    assert "note: merged 2 coincident points" in capsys.readouterr().out
    p = Problem.read(out / "p.json")          # what femnet problem writes, femnet solve reads
    assert p.n_nodes == 12 and p.n_segments == 13 and p.segment_lengths().min() > 0.2


def test_coincidence_tolerance_is_scale_free():
    lbar = np.mean([np.hypot(*np.diff(ln, axis=0).T).sum() for ln in LINES4])
    for s in (1e-120, 1e-3, 1.0, 1e6, 1e120):
        p = problem_from_fibres([ln * s for ln in LINES4], keep_ends=True)
        assert (p.n_nodes, p.n_segments) == (12, 13)
        np.testing.assert_allclose(p.fibre_kappa, (0.01 * lbar * s) ** 2, rtol=1e-12)
    # two points closer than VERTEX_TOL x the median piece are one; farther, two
    for gap, nodes in ((0.1 * VERTEX_TOL, 3), (100 * VERTEX_TOL, 4)):
        p = problem_from_fibres([A([[0, 0], [1, 0.]]), A([[1 + gap, 0], [2, 0.]])], keep_ends=True)
        assert p.n_nodes == nodes


@pytest.mark.parametrize("scale,extra,words", [
    (1e-200, [], "below 1e-140"),
    (1e200, [], "beyond 1e+140"),
    (1.0, ["--mu", "1e-306"], "--kappa: the default"),
])
def test_unrepresentable_scales_and_defaults_refused(dirs, capsys, scale, extra, words):
    src, out = dirs
    (src / "s.csv").write_text("".join(",".join(repr(float(c) * scale) for c in ln.ravel()) + "\n"
                                       for ln in LINES4))
    refused(capsys, ["problem", "--fibres", src / "s.csv", "--keep-ends", *extra,
                     "-o", out / "p.json"], out, "s.csv", words)


@pytest.mark.parametrize("kw,words", [
    (dict(box=[1, -1]), "box"), (dict(box=[1, 2, 3]), "box"), (dict(mu=np.nan), "mu"),
    (dict(kappa=True), "kappa"), (dict(kappa=-1.0), "kappa"),
])
def test_library_names_the_python_argument(kw, words):
    with pytest.raises(FemnetError, match=f"^{words}"):
        problem_from_fibres(LINES4, **kw)
    for bad, msg in (([A([0, 0, 1, 1.])], "polylines\\[0\\]: expected \\(k, 2\\)"),
                     ([A([[0, 0], [1, np.nan]])], "polylines\\[0\\]: non-finite"),
                     ([["a", "b"]], "polylines\\[0\\]")):
        with pytest.raises(FemnetError, match=msg):
            problem_from_fibres(bad)


# -- CT-FIRE ----------------------------------------------------------------------------------
X6 = np.array([[0, 0], [100, 100], [0, 100], [100, 0], [0, 50], [100, 50]], float)
V3 = [[1, 2], [3, 4], [5, 6]]


def ctfire(path, Xa, vs):
    import scipy.io
    Fa = np.zeros((1, len(vs)), dtype=[("v", object)])
    for i, v in enumerate(vs):
        Fa[0, i]["v"] = np.asarray(v)
    scipy.io.savemat(path, {"data": {"Xa": Xa, "Fa": Fa}})
    return path


@pytest.mark.parametrize("Xa,vs,words", [
    (X6, [[1, 2.5], *V3[1:]], "Fa(1).v: vertex number 2.5 is not a whole number"),
    (X6, [np.array([[1, 2], [3, 4]]), *V3[1:]], "Fa(1).v: expected a vector", ),
    (X6 + 1j, V3, "Xa: expected real numbers, got complex"),
    (X6, [np.array([1, 2]) + 0j, *V3[1:]], "Fa(1).v: expected vertex numbers, got complex"),
    (np.vstack([X6[:-1], [np.nan, 1]]), V3, "Xa: vertex 6 has a non-finite"),
    (np.vstack([X6[:-1], [np.inf, 1]]), V3, "Xa: vertex 6 has a non-finite"),
    ("text", V3, "Xa: expected real numbers, got text"),
    (X6, [np.array(["ab"]), *V3[1:]], "Fa(1).v: expected vertex numbers, got text"),
    (X6, [[0, 2], *V3[1:]], "vertex number 0 is not a whole number in 1..6"),
    (X6, [[1, 1e300], *V3[1:]], "not a whole number in 1..6"),
    (X6, [[1, np.nan], *V3[1:]], "vertex number nan"),
    (X6, [[1], *V3[1:]], "at least 2 vertices"),
])
def test_ctfire_bad_fields_one_line(dirs, capsys, Xa, vs, words):
    src, out = dirs
    path = ctfire(src / "ctFIREout_x.mat", Xa, vs)
    refused(capsys, ["problem", "--fibres", path, "--keep-ends", "-o", out / "p.json"], out, words)


def test_ctfire_fibres_named_as_in_the_file(dirs, capsys):
    src, out = dirs
    path = ctfire(src / "ctFIREout_d.mat", X6, [*V3, [2, 1]])              # Fa(4) repeats Fa(1)
    refused(capsys, ["problem", "--fibres", path, "-o", out / "p.json"], out,
            "fibre data.Fa(1) lies along fibre data.Fa(4)")


def test_ctfire_good_and_column_vectors(tmp_path):
    good = read_fibres(ctfire(tmp_path / "ctFIREout_a.mat", X6, V3))
    col = read_fibres(ctfire(tmp_path / "ctFIREout_b.MAT", X6, [A([[1], [2]]), *V3[1:]]))
    assert same_fibres(good, col) and same_fibres(good, [X6[[0, 1]], X6[[2, 3]], X6[[4, 5]]])


# -- problem JSON ------------------------------------------------------------------------------
G = json.dumps(GOOD)
PER = json.dumps({"femnet_problem": 1, "nodes": [[0.2, 0.5], [0.7, 0.5]], "box": [1, 1],
                  "material": {"mu": 1.0, "kappa": 0.1},
                  "fibres": [{"nodes": [0, 1, 0], "shifts": [[0, 0], [1, 0]]}]})
JSON_CASES = [
    (G[:-1] + ', "loads": []}', "key 'loads' appears twice"),
    (G.replace('"mu": 1.0', '"mu": 1.0, "mu": 2.0'), "key 'mu' appears twice"),
    (G.replace('"femnet_problem": 1', '"femnet_problem": true'), "femnet_problem: unsupported version true"),
    (G.replace('"femnet_problem": 1', '"femnet_problem": 1.0'), "femnet_problem: unsupported version 1.0"),
    (G.replace("[1, 0]", "[true, 0]"), "nodes[1][0]: expected a finite number, got true"),
    (G.replace("[0, 1, 2]", "[0, true, 2]"), "fibres[0].nodes[1]: expected a node index"),
    (G.replace('[0, 1]}', '[0, false]}'), "loads[0].force[1]: expected a finite number, got false"),
    (G.replace('"node": 2', '"node": true'), "loads[0].node: expected a node index"),
    (G.replace("[1, 0]", "[1" + "0" * 400 + ", 0]"), "an integer of 401 digits"),
    (G.replace("[1, 0]", "[1" + "0" * 5000 + ", 0]"), "an integer of 5001 digits"),
    (G.replace("[0, 1, 2]", "[0, 1" + "0" * 30 + ", 2]"), "node an integer of about 10^30 out of range"),
    (G.replace("[1, 0]", "[NaN, 0]"), "nodes[1][0]: expected a finite number, got NaN"),
    (G.replace('"kappa": 0.1', '"kappa": Infinity'), "material.kappa: expected a finite number, got Infinity"),
    (G.replace('"kappa": 0.1', '"kappa": 1e999'), "material.kappa: expected a finite number"),
    (PER.replace("[1, 0]]", "[true, 0]]"), "fibres[0].shifts[1][0]: expected an integer, got true"),
    (PER.replace("[1, 0]]", "[1e30, 0]]"), "fibres[0].shifts[1][0]: expected an integer, got 1e+30"),
    (PER.replace("[1, 0]]", "[1" + "0" * 30 + ", 0]]"), "magnitude at most 2147483647"),
    (PER.replace("[1, 0]]", "[10000000000, 0]]"), "magnitude at most 2147483647"),
]


@pytest.mark.parametrize("text,words", JSON_CASES, ids=range(len(JSON_CASES)))
def test_strict_json_one_line(dirs, capsys, text, words):
    src, out = dirs
    (src / "bad.json").write_text(text)
    refused(capsys, ["solve", src / "bad.json", "-o", out / "s.npz"], out, "bad.json: ", words)


@pytest.mark.parametrize("where", ["nodes", "mu", "box", "index", "shift"])
def test_library_dict_with_huge_integers_one_line(where):
    """``problem_from_dict`` on a Python dict (no JSON parser to stop them)."""
    from femnet.io.problemfile import problem_from_dict
    doc = json.loads(PER)
    huge = 10 ** 5000                         # beyond float range and Python's print limit
    if where == "nodes":
        doc["nodes"][1][0] = huge
    elif where == "mu":
        doc["material"]["mu"] = huge
    elif where == "box":
        doc["box"] = huge
    elif where == "index":
        doc["fibres"][0]["nodes"][1] = huge
    else:
        doc["fibres"][0]["shifts"][1][0] = huge
    with pytest.raises(FemnetError, match="an integer of about 10\\^5000") as exc:
        problem_from_dict(doc, "d")
    assert "\n" not in str(exc.value)


def test_json_with_a_byte_order_mark_reads(tmp_path):
    (tmp_path / "b.json").write_bytes(b"\xef\xbb\xbf" + G.encode())
    p = Problem.read(tmp_path / "b.json")
    assert p.n_nodes == 3 and np.allclose(p.force[2], [0, 1])


def test_device_and_directory_inputs_refused(dirs, capsys):
    src, out = dirs
    refused(capsys, ["problem", "--fibres", "/dev/zero", "-o", out / "p.json"], out,
            "/dev/zero: is a device")
    refused(capsys, ["problem", "--fibres", src, "-o", out / "p.json"], out, "Is a directory")
    with pytest.raises(FemnetError, match="is a device"):
        Problem.read("/dev/zero")          # read_problem: a device is never read to its end


# -- networkx graphs ---------------------------------------------------------------------------
def _graph(box=None, pos_b=(1.0, 0.0), **edge):
    nx = pytest.importorskip("networkx")
    g = nx.Graph(box=box)
    g.add_node("a", pos=(0.0, 0.0))
    g.add_node("b", pos=pos_b)
    g.add_edge("a", "b", **edge)
    return g


@pytest.mark.parametrize("make,words", [
    (lambda: _graph(pos_b=(1.0, np.nan)), "graph node 'b': 'pos' must be two finite numbers"),
    (lambda: _graph(pos_b="xy"), "'pos' attribute (x, y) of real numbers"),
    (lambda: _graph(pos_b=(0.0, 0.0)), "graph edge 'a' - 'b' has zero length"),
    (lambda: _graph(kappa=-1.0), "every 'kappa' must be a positive finite number"),
    (lambda: _graph(mu=True), "not booleans"),
    (lambda: _graph(box=[3, 3], shift=(1.5, 0)), "'shift' pairs of integers"),
    (lambda: _graph(box=[3, 3], shift=(10 ** 30, 0)), "'shift' integer pairs"),
    (lambda: _graph(box=[3, -3]), "every 'box' must be a positive finite number"),
])
def test_networkx_graph_checked(make, words):
    from femnet.problem.nx import from_networkx
    g = make()
    with pytest.raises(FemnetError) as exc:
        from_networkx(g, kappa=1.0)
    assert words in str(exc.value) and "\n" not in str(exc.value)
    g = _graph()
    g.add_edge("a", "a")
    with pytest.raises(FemnetError, match="'a' - 'a' has zero length"):
        from_networkx(g, kappa=1.0)
