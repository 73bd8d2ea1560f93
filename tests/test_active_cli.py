"""femnet active: the resumable HDF5 run through the generic runner, its table (text, CSV,
JSON), femnet modes / plot on its file, the linear-regime refusal, kill -9 and resume."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from femnet.active.store import COLUMNS, ActiveStore, is_active_file
from femnet.active.store import run_active
from femnet.active.study import SCALARS, make_active_params
from femnet.analysis.active import MEASURES
from femnet.active.study import VALUE_FIELDS
from femnet.cli import main
from tests.conftest import kill_when

BASE = ["active", "--L-over-lc", "29.1", "--lambda-over-L", "0.191", "--R", "0.6", "--seed", "3",
        "-q"]


@pytest.fixture(scope="module")
def run_h5(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("active") / "a.h5")
    assert main(BASE + ["-n", "8", "-o", path, "--workers", "1", "--forces", "1e-4", "1e-3"]) == 0
    return path


def same(a, b):
    """Two stores hold the same networks to the bit (timings aside)."""
    x, y = a.arrays(), b.arrays()
    keep = [k for k, name in enumerate(SCALARS) if name != "seconds"]
    assert list(x["status"]) == list(y["status"])
    assert np.array_equal(x["values"], y["values"], equal_nan=True)
    assert np.array_equal(x["placement"], y["placement"], equal_nan=True)
    assert np.array_equal(x["scalars"][:, keep], y["scalars"][:, keep], equal_nan=True)


def test_table_is_the_mean_of_the_networks(run_h5, capsys):
    s = ActiveStore.load(run_h5)
    assert s.n_done == 8 and s.n_ok == 8 and is_active_file(run_h5)
    v = s.arrays()["values"]
    assert v.shape == (8, 4, 2, 2, len(VALUE_FIELDS))
    A = v[..., MEASURES.index("A")]
    np.testing.assert_array_equal(v[..., VALUE_FIELDS.index("A_ref")], A)
    # linear regime: the extensile load is the contractile one negated, every level the same A
    np.testing.assert_allclose(A[:, :, 1], A[:, :, 0], rtol=1e-9)
    np.testing.assert_allclose(A[..., 1], A[..., 0], rtol=0)
    P = v[..., MEASURES.index("P_xx")] + v[..., MEASURES.index("P_yy")]
    np.testing.assert_allclose(P[..., 1], 10 * P[..., 0], rtol=1e-12)
    assert np.all(P[:, :, 0] < 0) and np.all(P[:, :, 1] > 0)       # contractile, extensile
    t = s.summary()
    row = t[(t[:, 0] == 0) & (t[:, 1] == 0) & (t[:, 2] == 1e-4)][0]
    assert row[COLUMNS.index("n")] == 8
    assert np.isclose(row[COLUMNS.index("A")], A[:, 0, 0, 0].mean(), rtol=1e-14)
    assert np.isclose(row[COLUMNS.index("A_se")], A[:, 0, 0, 0].std(ddof=1) / np.sqrt(8), rtol=1e-12)
    sc = s.arrays()["scalars"]
    assert np.all(sc[:, SCALARS.index("virial_error")] < 1e-8)
    assert np.all(sc[:, SCALARS.index("betti_error")] < 1e-7)
    assert main(["modes", run_h5, "--csv"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == "# n_done=8" and lines[1].split(",") == list(COLUMNS)
    assert len(lines) == 2 + 4 * 2 * 2 and lines[2].startswith("bond,contractile,0.0001,8,")
    assert main(["modes", run_h5, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["format"] == "femnet-active" and d["rows"][0]["kind"] == "bond" and len(d["rows"]) == 16
    assert main(["modes", run_h5]) == 0
    out = capsys.readouterr().out
    assert "L/l_c = 29.1, lambda/L = 0.191" in out and "8 of 8 networks" in out and "Betti" in out


def test_same_command_extends_to_the_same_bits(run_h5, tmp_path, capsys):
    path = str(tmp_path / "b.h5")
    assert main(BASE + ["-n", "5", "-o", path, "--workers", "1", "--forces", "1e-4", "1e-3"]) == 0
    assert main(BASE + ["-n", "8", "-o", path, "--workers", "2", "--block", "1",
                        "--forces", "1e-4", "1e-3"]) == 0
    same(ActiveStore.load(path), ActiveStore.load(run_h5))
    capsys.readouterr()
    assert main(BASE + ["-n", "8", "-o", path, "--forces", "1e-4", "1e-3", "--csv"]) == 0
    assert capsys.readouterr().out.splitlines()[0] == "# n_done=8"


def test_errors_are_one_line_and_leave_nothing(run_h5, tmp_path, capsys):
    out = str(tmp_path / "x.h5")
    for extra, msg in (
            (["--forces", "0.5", "0.1"], "argument --forces: levels beyond 0.001 kappa/l_c^2 are one "
                                         "nonlinear path: give them increasing"),
            (["--forces", "1e-4", "--path", "track"], "--path, --error-tol and --segment-elements apply "
                                                      "to force levels beyond the linear regime"),
            (["--forces", "1", "--segment-elements", "0"], "argument --segment-elements: expected a "
                                                           "positive integer or auto"),
            (["--forces", "-1"], "argument --forces: expected a positive"),
            (["--box", "1.5"], "argument --box: expected a side > 2"),
            (["--window", "0.5", "0.2"], "argument --window: expected RMIN < RMAX"),
            (["--kinds", "motor"], "argument --kinds: invalid choice"),
            (["--solver", "amg:tol=1"], "argument --solver")):
        base = [a for a in BASE if a not in ("--R", "0.6")] if "--box" in extra else BASE
        assert main(base + ["-n", "2", "-o", out] + extra) == 2
        err = capsys.readouterr().err
        assert err.startswith("femnet: error: ") and msg in err and err.count("\n") == 1, err
        assert not os.path.exists(out)
    assert main(BASE[:-3] + ["--seed", "4", "-q", "-n", "9", "-o", run_h5, "--forces", "1e-4", "1e-3"]) == 2
    assert "was made with seed = 3, not 4" in capsys.readouterr().err
    assert main(["modes", run_h5, "--r-min", "0.1"]) == 2
    assert "--r-min applies to ensemble files" in capsys.readouterr().err


def test_plot_draws_active_files(run_h5, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    assert main(["plot", run_h5, run_h5, "-o", str(tmp_path / "figs")]) == 0
    paths = capsys.readouterr().out.split()
    assert [os.path.basename(p) for p in paths] == ["active_A_by_kind.png", "active_A_histograms.png"]
    assert all(os.path.getsize(p) > 0 for p in paths)


def test_periodic_boxes_and_inclusions(tmp_path):
    p = make_active_params(29.1, 2, box=2.5, lam=0.191, kinds=["bond", "inclusion"])
    s = run_active(str(tmp_path / "box.h5"), 2, p, workers=1, progress=False)
    assert s.n_ok == 2
    v = s.arrays()["values"]
    assert np.all(np.isfinite(v[..., MEASURES.index("A")]))
    sc = s.arrays()["scalars"]
    assert np.all(sc[:, SCALARS.index("betti_error")] < 1e-7)
    assert s.arrays()["placement"][0, 1, -1] > 1          # an inclusion pulls several nodes


def test_kill9_then_resume_is_identical(tmp_path):
    n = 40
    args = BASE[:-1] + ["-n", str(n), "--workers", "1", "--flush-interval", "0", "-q"]
    ref = str(tmp_path / "ref.h5")
    assert main(args + ["-o", ref]) == 0
    path = str(tmp_path / "killed.h5")
    cmd = [sys.executable, "-m", "femnet"] + args + ["-o", path]
    kill_when(cmd, lambda: os.path.exists(path) and ActiveStore.load(path).n_done >= 3)
    assert 3 <= ActiveStore.load(path).n_done < n, "the run finished before it could be killed"
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    same(ActiveStore.load(path), ActiveStore.load(ref))


def test_dask_scheduler_gives_the_same_bits(run_h5, tmp_path):
    distributed = pytest.importorskip("distributed")
    path = str(tmp_path / "dask.h5")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        assert main(BASE + ["-n", "8", "-o", path, "--forces", "1e-4", "1e-3", "--block", "2",
                            "--scheduler", cluster.scheduler_address]) == 0
    same(ActiveStore.load(path), ActiveStore.load(run_h5))


def test_file_opens_with_plain_h5py(run_h5):
    import h5py
    with h5py.File(run_h5, "r") as f:
        a = f.attrs
        assert a["format"] == "femnet-active" and a["format_version"] == 2
        assert json.loads(a["parameters"])["levels"] == [1e-4, 1e-3]
        assert "SeedSequence(seed, spawn_key=(i, 1, KINDS.index(k)))" in a["seed_scheme"]
        assert json.loads(f["values"].attrs["fields"]) == list(VALUE_FIELDS)
        assert json.loads(f["table"].attrs["columns"]) == list(COLUMNS)
        assert f["values"].shape == (8, 4, 2, 2, len(VALUE_FIELDS)) and a["n_done"] == 8
        assert f["levels_done"].shape == (8, 4, 2) and np.all(f["levels_done"][...] == 2)


@pytest.mark.slow
def test_example_14_tiny(tmp_path):
    pytest.importorskip("matplotlib")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = tmp_path / "figs"
    res = subprocess.run([sys.executable, os.path.join(root, "examples", "14_active_linear.py"),
                          "--runs", str(tmp_path / "runs"), "--out", str(out), "--discs", "3",
                          "--boxes", "2", "--chords", "2", "--workers", "1"], check=True,
                         env=dict(os.environ, PYTHONPATH=root), capture_output=True, text=True)
    assert sorted(os.listdir(out)) == ["active_A_by_kind.png", "active_A_histograms.png",
                                       "active_chord_transmission.png", "active_chords.csv",
                                       "active_linear.csv", "active_linear_summary.json"]
    assert "| disc | 0.089 | bond | 3 |" in res.stdout and "| box | 0.412 | inclusion | 2 |" in res.stdout
    s = json.load(open(out / "active_linear_summary.json"))
    assert s["disc_0.191_bond"]["n"] == 3 and len(s["chords_0.191"]["A"]) == 12
