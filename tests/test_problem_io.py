"""Problem inputs: fibre tables, CT-FIRE files, networkx, and the command line."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from femnet.errors import FemnetError
from femnet.problem import Problem, solve
from femnet.io.fibres import read_fibres
from femnet.problem.fibres import problem_from_fibres


def brute_force_crossings(lines, box=None):
    """All crossings of straight lines, O(N^2), minimum image when periodic."""
    out = []
    for i in range(len(lines)):
        for j in range(i + 1, len(lines)):
            p, r = lines[i][0], lines[i][1] - lines[i][0]
            q, s = lines[j][0], lines[j][1] - lines[j][0]
            d = q - p
            if box is not None:
                # p + t r = q + u s + k box for the nearest images
                for kx in (-1, 0, 1):
                    for ky in (-1, 0, 1):
                        dd = d + np.array([kx, ky]) * box
                        den = r[0] * s[1] - r[1] * s[0]
                        t = (dd[0] * s[1] - dd[1] * s[0]) / den
                        u = (dd[0] * r[1] - dd[1] * r[0]) / den
                        if 0 <= t <= 1 and 0 <= u <= 1:
                            out.append((i, j))
                continue
            den = r[0] * s[1] - r[1] * s[0]
            t = (d[0] * s[1] - d[1] * s[0]) / den
            u = (d[0] * r[1] - d[1] * r[0]) / den
            if 0 <= t <= 1 and 0 <= u <= 1:
                out.append((i, j))
    return out


def sticks(n, W, seed):
    rng = np.random.default_rng(seed)
    c, a = rng.random((n, 2)) * W, rng.random(n) * np.pi
    t = np.column_stack([np.cos(a), np.sin(a)])
    return [np.array([ci - 0.5 * ti, ci + 0.5 * ti]) for ci, ti in zip(c, t)]


@pytest.mark.parametrize("box", [None, 3.0])
def test_every_crossing_becomes_a_shared_node(box):
    lines = sticks(80, 3.0, 2)
    p = problem_from_fibres(lines, box=None if box is None else [box, box], keep_ends=True)
    expected = brute_force_crossings(lines, None if box is None else np.array([box, box]))
    # with --keep-ends every fibre keeps its ends: nodes = 2 ends per fibre + crossings
    assert p.n_nodes == 2 * len(lines) + len(expected)
    assert p.n_segments == len(lines) + 2 * len(expected)
    inc = np.unique(np.column_stack([np.repeat(p.filament, 2), p.segments.ravel()]), axis=0)
    shared = np.bincount(inc[:, 1], minlength=p.n_nodes) == 2
    assert shared.sum() == len(expected)
    # segment vectors follow their fibres (periodic images included)
    v = p.segment_vectors()
    t = np.array([l[1] - l[0] for l in lines])[p.filament]
    assert np.abs(v[:, 0] * t[:, 1] - v[:, 1] * t[:, 0]).max() < 1e-12
    assert np.all(np.einsum("ij,ij->i", v, t) > 0)


def test_pruning_removes_dangling_ends():
    lines = sticks(120, 3.0, 3)
    p = problem_from_fibres(lines)
    inc = np.unique(np.column_stack([np.repeat(p.filament, 2), p.segments.ravel()]), axis=0)
    on = np.bincount(inc[:, 1], minlength=p.n_nodes)
    ends = np.concatenate([p.segments[p.fibre_start[:-1], 0], p.segments[p.fibre_start[1:] - 1, 1]])
    assert np.all(on[ends] >= 2)               # every fibre starts and ends at a crosslink
    xl = on >= 2
    per_fibre = np.bincount(inc[:, 0], weights=xl[inc[:, 1]])
    assert per_fibre.min() >= 2


def test_polylines_share_vertices_and_closed_fibres():
    # a square lattice given as polylines through shared vertices: every vertex a crosslink
    n = 4
    rows = [np.array([[i, j] for i in range(n)], float) for j in range(n)]
    cols = [np.array([[i, j] for j in range(n)], float) for i in range(n)]
    p = problem_from_fibres(rows + cols, keep_ends=True)
    assert p.n_nodes == n * n and p.n_segments == 2 * n * (n - 1)
    ring = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], float)
    q = problem_from_fibres([ring, np.array([[0.5, -1], [0.5, 2]])], keep_ends=True)
    assert q.closed[0] and not q.closed[1]
    assert q.fibre_nodes(0)[0] == q.fibre_nodes(0)[-1]


def test_csv_formats_and_errors(tmp_path):
    lines = sticks(50, 3.0, 5)
    straight = tmp_path / "s.csv"
    straight.write_text("x0,y0,x1,y1\n" + "\n".join(",".join(map(repr, l.ravel().tolist())) for l in lines))
    poly = tmp_path / "p.csv"
    poly.write_text("fibre,x,y\n" + "\n".join(f"{k},{x!r},{y!r}" for k, l in enumerate(lines) for x, y in l.tolist()))
    a, b = read_fibres(straight), read_fibres(poly)
    assert len(a) == len(b) == 50 and all(np.array_equal(u, v) for u, v in zip(a, b))
    bad = tmp_path / "bad.csv"
    for text, msg in [("1,2,3,4\n1,2,x,4\n", "line 2"), ("1,2\n", "columns"),
                      ("f,x,y\n0,0,0\n1,1,1\n1,2,2\n0,3,3\n", "contiguous"), ("", "empty")]:
        bad.write_text(text)
        with pytest.raises(FemnetError, match=msg):
            read_fibres(bad)


def test_ctfire_mat_file(tmp_path):
    import scipy.io
    lines = sticks(40, 3.0, 6)
    X = np.concatenate(lines) * 100.0                         # pixels
    Fa = np.zeros((1, len(lines)), dtype=[("v", object)])
    for i in range(len(lines)):
        Fa[0, i]["v"] = np.array([[2 * i + 1, 2 * i + 2]], float)   # 1-based, as MATLAB writes
    scipy.io.savemat(tmp_path / "ctFIREout_x.mat", {"data": {"Xa": X, "Fa": Fa}})
    got = read_fibres(tmp_path / "ctFIREout_x.mat")
    assert len(got) == len(lines)
    assert all(np.allclose(g, 100 * l) for g, l in zip(got, lines))
    scipy.io.savemat(tmp_path / "other.mat", {"x": np.ones(3)})
    with pytest.raises(FemnetError, match="CT-FIRE"):
        read_fibres(tmp_path / "other.mat")


def test_networkx_round_trip():
    pytest.importorskip("networkx")
    from femnet.problem.nx import from_networkx, to_networkx
    p = problem_from_fibres(sticks(150, 3.0, 7), box=[3.0, 3.0], kappa=1e-3)
    q = from_networkx(to_networkx(p))
    assert q.n_fibres == p.n_fibres and q.n_segments == p.n_segments
    p.strain = q.strain = np.array([[0.0, 0.01], [0.01, 0.0]])
    np.testing.assert_allclose(solve(q).energy, solve(p).energy, rtol=1e-10)


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "femnet", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd)


def test_cli_problem_and_solve(tmp_path):
    lines = sticks(200, 3.0, 8)
    csv = tmp_path / "f.csv"
    csv.write_text("\n".join(",".join(map(repr, l.ravel().tolist())) for l in lines))
    r = cli("problem", "--fibres", csv, "--box", 3, 3, "--kappa", 1e-3, "-o", tmp_path / "p.json")
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "p.json").read_text())
    doc["strain"] = [[0.0, 0.01], [0.01, 0.0]]
    (tmp_path / "p.json").write_text(json.dumps(doc))
    r = cli("solve", tmp_path / "p.json", "-o", tmp_path / "sol.npz", "--vtu", tmp_path / "sol.vtu")
    assert r.returncode == 0, r.stderr
    with np.load(tmp_path / "sol.npz", allow_pickle=False) as d:
        for k in ("displacement", "rotation", "axial_force", "shear_force", "moment",
                  "stretch_energy", "bend_energy", "reaction", "residual", "status"):
            assert k in d.files, k
        assert d["rotation"].shape == (len(d["segments"]), 2)
        assert float(d["residual"]) <= 1e-10
    import meshio
    m = meshio.read(tmp_path / "sol.vtu")
    assert "axial_force" in m.cell_data
    # bad problem: one line, exit 2, no output file left behind
    doc["fibres"][0]["kappa"] = -1
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    r = cli("solve", tmp_path / "bad.json", "-o", tmp_path / "bad.npz")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "femnet: error:" in r.stderr
    assert "fibres[0].kappa" in r.stderr and not (tmp_path / "bad.npz").exists()
    (tmp_path / "nojson.json").write_text("{nodes: 1")
    r = cli("solve", tmp_path / "nojson.json", "-o", tmp_path / "bad.npz")
    assert r.returncode == 2 and "not JSON" in r.stderr


def test_cli_network_to_problem(tmp_path):
    r = cli("network", "--R", 1, "--seed", 3, "-o", tmp_path / "net.npz")
    assert r.returncode == 0, r.stderr
    r = cli("problem", "--network", tmp_path / "net.npz", "--force", 0, 1, "-o", tmp_path / "p.json")
    assert r.returncode == 0, r.stderr
    p = Problem.read(tmp_path / "p.json")
    o = p.metadata["origin"]
    assert np.allclose(p.force[o], [0, 1]) and p.fix[:, :2].any()
    r = cli("solve", tmp_path / "net.npz", "--angle", 90, "-o", tmp_path / "s.npz")
    assert r.returncode == 0, r.stderr
    with np.load(tmp_path / "s.npz", allow_pickle=False) as d:
        assert "axial_force" in d.files and "reaction" in d.files


def test_example_09_user_network(tmp_path):
    pytest.importorskip("pyvista")
    from pathlib import Path
    script = Path(__file__).resolve().parents[1] / "examples" / "09_user_network.py"
    r = subprocess.run([sys.executable, str(script), "-o", str(tmp_path), "--fibres", "150",
                        "--width", "3"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "WARN" not in r.stderr and "X server" not in r.stderr, r.stderr   # off-screen, quietly
    assert (tmp_path / "axial_force.png").stat().st_size > 20000
    with np.load(tmp_path / "solution.npz", allow_pickle=False) as d:
        # reactions balance: nothing else loads this network
        assert np.abs(d["reaction"].sum(0)).max() < 1e-7 * np.abs(d["reaction"]).max()


GOOD = {"femnet_problem": 1, "nodes": [[0, 0], [1, 0], [2, 0]], "material": {"mu": 1.0, "kappa": 0.1},
        "fibres": [{"nodes": [0, 1, 2]}], "supports": [{"node": 0, "fix": ["x", "y", "theta"]}],
        "loads": [{"node": 2, "force": [0, 1]}]}
PROBLEM_BATTERY = [
    (["problem", "--fibres", "{csv}", "--kappa", "-1", "-o", "{out}/p.json"], ["--kappa"]),
    (["problem", "--fibres", "{csv}", "--mu", "nan", "-o", "{out}/p.json"], ["--mu"]),
    (["problem", "--fibres", "{csv}", "--box", "3", "-o", "{out}/p.json"], ["--box"]),
    (["problem", "--fibres", "{csv}", "--box", "0", "3", "-o", "{out}/p.json"], ["--box"]),
    (["problem", "--fibres", "{csv}", "--crosslinks", "spring", "-o", "{out}/p.json"], ["--k-theta"]),
    (["problem", "--fibres", "{csv}", "--k-theta", "-1", "-o", "{out}/p.json"], ["--k-theta"]),
    (["problem", "--fibres", "{bad_csv}", "-o", "{out}/p.json"], ["line 2"]),
    (["problem", "--fibres", "{out}/missing.csv", "-o", "{out}/p.json"], ["no such file"]),
    (["problem", "--fibres", "{csv}", "-o", "/nonexistent/p.json"], ["-o", "does not exist"]),
    (["problem", "--network", "{csv}", "-o", "{out}/p.json"], ["not a readable .npz"]),
    (["problem", "-o", "{out}/p.json"], ["required"]),
    (["solve", "{bad_json}", "-o", "{out}/s.npz"], ["fibres[0].nodes[1]", "out of range"]),
    (["solve", "{floppy_json}", "-o", "{out}/s.npz"], ["free body"]),
    (["solve", "{not_json}", "-o", "{out}/s.npz"], ["not JSON"]),
    (["solve", "{good_json}", "--min-segment", "0", "-o", "{out}/s.npz"], ["--min-segment"]),
    (["solve", "{good_json}", "-o", "{out}/s.npz", "--vtu", "/nonexistent/s.vtu"], ["--vtu"]),
    (["solve", "{good_json}", "--nonlinear", "--steps", "0", "-o", "{out}/s.npz"], ["--steps"]),
]


@pytest.mark.parametrize("argv,words", PROBLEM_BATTERY, ids=[" ".join(a[:3]) for a, _ in PROBLEM_BATTERY])
def test_problem_commands_refuse_bad_input(tmp_path, capsys, argv, words):
    from tests.test_hardening import one_line
    src = tmp_path / "src"
    src.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    (src / "f.csv").write_text("0,0,1,1\n0,1,1,0\n")
    (src / "bad.csv").write_text("0,0,1,1\n0,1,x,0\n")
    bad = dict(GOOD, fibres=[{"nodes": [0, 7, 2]}])
    floppy = dict(GOOD, supports=[])
    for name, doc in (("good", GOOD), ("bad", bad), ("floppy", floppy)):
        (src / f"{name}.json").write_text(json.dumps(doc))
    (src / "not.json").write_text("{nodes")
    subs = dict(out=str(out), csv=str(src / "f.csv"), bad_csv=str(src / "bad.csv"),
                bad_json=str(src / "bad.json"), floppy_json=str(src / "floppy.json"),
                not_json=str(src / "not.json"), good_json=str(src / "good.json"))
    line = one_line(capsys, [a.format(**subs) for a in argv])
    for w in words:
        assert w in line, (line, w)
    assert os.listdir(out) == []
