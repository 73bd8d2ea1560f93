"""Command line: femnet ensemble / modes / plot, the CSV contract, one-line
errors, and resume after kill -9."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from femnet.cli import main
from femnet.ensemble import Store
from femnet.ensemble.analysis import CSV_FIELDS

BASE = ["ensemble", "--L-over-lc", "29.1", "--lambda-over-L", "0.191", "--R", "0.5",
        "--radial-bins", "6", "--angular-bins", "16", "--cart-bins", "6", "--batches", "8",
        "--seed", "5", "-q"]


@pytest.fixture(scope="module")
def run_h5(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("cli") / "run.h5")
    assert main(BASE + ["-n", "10", "-o", path, "--workers", "1"]) == 0
    return path


def test_modes_csv_contract(run_h5, capsys):
    assert main(["modes", run_h5, "--csv"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == "# n_done=10"
    header = lines[1].split(",")
    assert header == ["r"] + [x for f in CSV_FIELDS for x in (f, f + "_se")]
    assert header[1:5] == ["g_r_0", "g_r_0_se", "g_r_2", "g_r_2_se"]
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[2:]])
    assert rows.shape == (6, len(header))
    np.testing.assert_allclose(rows[:, 0], (np.arange(6) + 0.5) * 0.5 / 6)
    sf = rows[:, header.index("sfrac_perp")]
    assert np.all((sf > 0) & (sf <= 1))


def test_modes_text_and_json(run_h5, capsys):
    import json
    assert main(["modes", run_h5]) == 0
    out = capsys.readouterr().out
    assert "g_f_2" in out and "xi/lambda" in out and "affine shear modulus" in out
    assert main(["modes", run_h5, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_done"] == 10 and "g_f_2" in d["decay_lengths"] and len(d["bins"]["r"]) == 6


def test_same_command_extends(run_h5, tmp_path):
    p2 = str(tmp_path / "straight.h5")
    assert main(BASE + ["-n", "14", "-o", p2, "--workers", "2"]) == 0
    import shutil
    p1 = str(tmp_path / "ext.h5")
    shutil.copy(run_h5, p1)
    assert main(BASE + ["-n", "14", "-o", p1, "--workers", "2"]) == 0
    a, b = Store.load(p1), Store.load(p2)
    assert a.n_done == b.n_done == 14
    assert np.array_equal(a.polar, b.polar) and np.array_equal(a.energy, b.energy)


def one_line_error(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("femnet: error: ") and "\n" not in err
    return err


def test_bad_parameters_one_line(run_h5, tmp_path, capsys):
    out = str(tmp_path / "x.h5")
    one_line_error(capsys, ["ensemble", "--L-over-lc", "-3", "-n", "2", "-o", out])
    one_line_error(capsys, ["ensemble", "--lambda-over-L", "0", "-n", "2", "-o", out])
    one_line_error(capsys, ["ensemble", "--R", "-1", "-n", "2", "-o", out])
    one_line_error(capsys, ["ensemble", "-n", "-5", "-o", out])
    one_line_error(capsys, ["ensemble", "-n", "2", "--workers", "0", "-o", out])
    one_line_error(capsys, ["ensemble", "-n", "2", "--radial-bins", "0", "-o", out])
    assert not os.path.exists(out)
    e = one_line_error(capsys, BASE[:-3] + ["--seed", "6", "-n", "12", "-o", run_h5])
    assert "was made with seed" in e
    one_line_error(capsys, ["modes", str(tmp_path / "missing.h5")])
    import h5py
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = 1
    one_line_error(capsys, ["modes", str(tmp_path / "other.h5")])


def test_plot_all_figures(run_h5, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "figs"
    assert main(["plot", run_h5, run_h5, "-o", str(out)]) == 0
    names = sorted(os.listdir(out))
    for k in range(1, 17):
        assert any(n.startswith(f"fig{k:02d}") for n in names), k
    assert all((out / n).stat().st_size > 1000 for n in names)


def test_kill9_then_resume_is_identical(tmp_path):
    n = 80
    args = [a for a in BASE if a != "-q"] + ["-n", str(n), "--workers", "1", "--flush-interval", "0"]
    ref = str(tmp_path / "ref.h5")
    assert main(args + ["-o", ref, "-q"]) == 0
    path = str(tmp_path / "killed.h5")
    cmd = [sys.executable, "-m", "femnet"] + args + ["-o", path, "-q"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0, done = time.time(), 0
    try:
        while time.time() - t0 < 60:
            time.sleep(0.02)
            if os.path.exists(path):
                try:
                    done = Store.load(path).n_done
                except Exception:      # noqa: BLE001  (never expected: writes are atomic)
                    raise
                if done >= 3:
                    break
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    partial = Store.load(path)
    assert 3 <= partial.n_done < n, "the run finished before it could be killed"
    subprocess.run(cmd, check=True)
    a, b = Store.load(path), Store.load(ref)
    assert a.n_done == n
    for k in ("polar", "energy", "scalars", "cart"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert a.fail_index == b.fail_index
