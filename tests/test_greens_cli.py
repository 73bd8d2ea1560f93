"""femnet greens on the command line: the modes/plot contract on greens files,
1 vs 2 workers (and Dask) bit-identical, kill -9 and resume, one-line errors."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from femnet.cli import main
from femnet.ensemble import Store
from femnet.ensemble.analysis import CSV_FIELDS, Ensemble

BASE = ["greens", "--L-over-lc", "15", "--lambda-over-L", "0.191", "--box", "2.5",
        "--sources", "4", "--seed", "5", "--radial-bins", "10", "--angular-bins", "16",
        "--batches", "4", "-q"]


def same(a, b):
    for k in ("polar", "energy", "scalars", "cart"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert a.fail_index == b.fail_index and a.n_done == b.n_done


@pytest.fixture(scope="module")
def g1(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("g") / "g1.h5")
    assert main(BASE + ["-n", "6", "--workers", "1", "-o", path]) == 0
    return path


def test_modes_csv_contract_on_a_greens_file(g1, capsys):
    assert main(["modes", g1, "--csv"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "# n_done=6"
    assert lines[1].split(",") == ["r"] + [x for f in CSV_FIELDS for x in (f, f + "_se")]
    assert len(lines) == 2 + 10
    e = Ensemble.load(g1)
    assert e.problem == "greens" and e.R == 1.25 and e.fit_r_max == 0.625
    assert e.store.scalars[:, 0].sum() == 4 * e.n_ok            # source samples
    g = e.modes()["g_r_0"][0]
    assert np.all(np.isfinite(g)) and g[2] > 0
    assert "periodic W/L=2.5" in e.label()


def test_workers_and_dask_identical(g1, tmp_path):
    p2 = str(tmp_path / "g2.h5")
    assert main(BASE + ["-n", "6", "--workers", "2", "--block", "1", "-o", p2]) == 0
    same(Store.load(p2), Store.load(g1))
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        p3 = str(tmp_path / "g3.h5")
        assert main(BASE + ["-n", "6", "--scheduler", cluster.scheduler_address, "-o", p3]) == 0
    same(Store.load(p3), Store.load(g1))


def test_extend_resume_and_parameter_mismatch(g1, tmp_path, capsys):
    p = str(tmp_path / "e.h5")
    assert main(BASE + ["-n", "3", "--workers", "1", "-o", p]) == 0
    assert main(BASE + ["-n", "6", "--workers", "1", "-o", p]) == 0
    same(Store.load(p), Store.load(g1))
    capsys.readouterr()
    assert main(with_option("--sources", "5") + ["-n", "7", "-o", p]) == 2
    assert "n_sources" in capsys.readouterr().err


def test_plot_reads_a_greens_file(g1, tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "figs"
    assert main(["plot", g1, "-o", str(out)]) == 0
    names = os.listdir(out)
    assert any(n.startswith("fig04") for n in names) and not any(n.startswith("fig01") for n in names)


def with_option(flag, value):
    base = list(BASE)
    if flag in base:
        base[base.index(flag) + 1] = value
        return base
    return base + [flag, value]


@pytest.mark.parametrize("flag,value,msg", [
    ("--box", "1.5", "--box"), ("--sources", "0", "--sources"),
    ("--solver", "amg", "direct solver"), ("-n", "-1", "-n")])
def test_bad_input_one_line(tmp_path, capsys, flag, value, msg):
    argv = with_option(flag, value)
    if flag != "-n":
        argv += ["-n", "1"]
    assert main(argv + ["--workers", "1", "-o", str(tmp_path / "bad.h5")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("femnet: error:") and msg in err and len(err.splitlines()) == 1


def test_more_sources_than_crosslinks_excludes_the_network(tmp_path, capsys):
    """Counted as a generation failure; every network failed: exit status 2 with the reason,
    and the new file, without one usable network, is not left (far more sources than the
    estimated crosslinks: refused up front, tests/test_hardening3.py)."""
    p = str(tmp_path / "many.h5")
    assert main(with_option("--sources", "1500") + ["-n", "1", "--workers", "1", "-o", p]) == 2
    assert "(generation: 1); network 0: network has 887 crosslinks, fewer than the 1500 sources" \
        in capsys.readouterr().err
    assert os.listdir(tmp_path) == []


def test_greens_on_a_disc_file_is_an_error(tmp_path, capsys):
    p = str(tmp_path / "disc.h5")
    assert main(["ensemble", "--R", "0.5", "-n", "1", "--workers", "1", "-q", "-o", p]) == 0
    assert main(BASE + ["-n", "1", "-o", p]) == 2
    assert "disc" in capsys.readouterr().err


def test_kill9_then_resume_is_identical(tmp_path):
    n = 40
    args = [a for a in BASE if a != "-q"] + ["-n", str(n), "--workers", "1", "--flush-interval", "0"]
    ref = str(tmp_path / "ref.h5")
    assert main(args + ["-o", ref, "-q"]) == 0
    path = str(tmp_path / "killed.h5")
    cmd = [sys.executable, "-m", "femnet"] + args + ["-o", path, "-q"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    try:
        while time.time() - t0 < 120:
            time.sleep(0.02)
            if os.path.exists(path) and Store.load(path).n_done >= 3:
                break
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert 3 <= Store.load(path).n_done < n, "the run finished before it could be killed"
    subprocess.run(cmd, check=True)
    same(Store.load(path), Store.load(ref))


def test_bench_greens_case_runs():
    """Smoke test of ``femnet bench greens`` (structure only; no timing asserted)."""
    from femnet.bench.cases import CASES
    rows = CASES["greens"](n=1, box=2.5, R=0.5, sources=(2, 4))
    assert [r["sources"] for r in rows] == [1, 2, 4]
    assert all(r["per_network_s"] > 0 for r in rows)
