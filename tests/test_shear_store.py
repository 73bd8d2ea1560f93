"""``femnet shear -o run.h5``: the resumable HDF5 runner (kill -9, workers, Dask, failures, keys)."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from femnet.cli import main
from femnet.nonlinear.segments import TENSION_TOL
from femnet.nonlinear.shear import COLUMNS, ERROR_TOL, FIELDS, SHEAR_OPTIONS, shear_run, strain_steps
from femnet.nonlinear.shear_store import (PER_NETWORK, ShearStore, make_shear_params, run_shear,
                                          shear_result)

#: tiny networks (574-614 dofs, ~0.5 s per curve)
NET = ["--L-over-lc", "8", "--lambda-over-L", "0.191", "--box", "2.1", "--seed", "1",
       "--strain-max", "0.1", "--steps", "3", "--log-from", "1e-3"]
STRAINS = strain_steps(0.1, 3, "log", 1e-3)


def params():
    return make_shear_params(8.0, [2.1, 2.1], 1, STRAINS, lam=0.191)


def contents(path):
    """Every dataset of a shear file except the wall times (``seconds``)."""
    with h5py.File(path, "r") as f:
        return {k: (f[k].asstr()[...] if f[k].dtype.kind == "O" else f[k][...])
                for k in f if k != "seconds"}


def assert_same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k


@pytest.fixture(scope="module")
def ref(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("shear") / "ref.h5")
    run_shear(path, 4, params(), workers=1, progress=False)
    return contents(path)


def test_workers_and_block_sizes_give_the_same_bits(tmp_path, ref):
    path = str(tmp_path / "w2.h5")
    run_shear(path, 4, params(), workers=2, block=1, progress=False)
    assert_same(contents(path), ref)


def test_dask_scheduler_gives_the_same_bits(tmp_path, ref):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        path = str(tmp_path / "dask.h5")
        run_shear(path, 4, params(), scheduler=cluster.scheduler_address, block=1, progress=False)
    assert_same(contents(path), ref)


def test_extend_and_rerun_give_the_same_bits(tmp_path, ref):
    path = str(tmp_path / "ext.h5")
    run_shear(path, 2, params(), workers=1, progress=False)
    assert ShearStore.load(path).n_done == 2
    run_shear(path, 4, params(), workers=2, progress=False)
    run_shear(path, 3, params(), workers=1, progress=False)      # fewer than done: nothing changes
    assert_same(contents(path), ref)


def test_file_opens_with_plain_h5py_and_has_the_documented_keys(tmp_path, ref):
    path = str(tmp_path / "f.h5")
    assert main(["shear", *NET, "-n", "2", "-o", path, "-q"]) == 0
    with h5py.File(path, "r") as f:
        a = f.attrs
        assert a["format"] == "femnet-shear" and a["format_version"] == 1
        assert a["femnet_version"] and a["femnet_version_last"]
        assert a["n_done"] == 2 and a["n_requested"] == 2 and a["n_ok"] == 2
        assert a["seed"] == 1 and a["L_over_lc"] == 8.0 and list(a["box"]) == [2.1, 2.1]
        p = json.loads(a["parameters"])
        assert p["steps"] == 3 and p["spacing"] == "log" and p["lam"] == 0.191 and p["wrap"] == "both"
        # the rule's later keywords recorded, though the command line leaves them out
        assert json.loads(a["keywords"]) == {"L": 1.0, "wrap": "both", "lam": 0.191,
                                             "segment_elements": "auto", "tension_tol": TENSION_TOL,
                                             "error_tol": ERROR_TOL, "onset": True}
        assert json.loads(a["status_counts"]) == {"ok": 2}
        assert "seed + i" in a["seed_scheme"]
        assert json.loads(f["table"].attrs["columns"]) == list(COLUMNS)
        np.testing.assert_array_equal(f["strain"][...], STRAINS)
        assert list(f["seed"][...]) == [1, 2]
        assert list(f["status"].asstr()[...]) == ["ok", "ok"]
        for k in FIELDS:
            assert f[f"network_{k}"].shape == (2, 4)
        for k in PER_NETWORK:
            assert len(f[k]) == 2, k
        assert f["iterations"].shape == (2, 3) and np.all(f["iterations"][...] > 0)
        assert f["table"].shape == (4, len(COLUMNS))
        # the curves are those of the Python runner (same seeds), the table their mean
        np.testing.assert_array_equal(f["network_stress"][...], ref["network_stress"][:2])
        np.testing.assert_array_equal(f["table"][:, COLUMNS.index("stress")],
                                      f["network_stress"][...].mean(axis=0))


def _rows(text):
    return [line.split(",") for line in text.strip().splitlines()]


def test_h5_run_prints_the_csv_table_of_the_plain_run_and_npz_keeps_its_format(tmp_path, capsys):
    assert main(["shear", *NET, "-n", "2", "--csv", "-o", str(tmp_path / "a.npz")]) == 0
    plain = capsys.readouterr().out
    with np.load(tmp_path / "a.npz") as z:
        assert str(z["format"]) == "femnet-shear" and z["network_stress"].shape == (2, 4)
    path = str(tmp_path / "a.h5")
    assert main(["shear", *NET, "-n", "2", "--csv", "-o", path, "-q"]) == 0
    assert capsys.readouterr().out == plain
    # the npz holds the HDF5 file's datasets under their names, the same numbers (io.shear)
    from femnet.io.shear import load_shear
    npz, h5 = load_shear(tmp_path / "a.npz"), contents(path)
    for k in (*PER_NETWORK, "strain", "table", *(f"network_{f}" for f in FIELDS)):
        if k != "seconds":
            np.testing.assert_array_equal(npz[k], h5[k], err_msg=k)
    np.testing.assert_array_equal(npz["seeds"], npz["seed"])
    # a file written before ``seed`` (``seeds`` alone) reads under the new name
    with np.load(tmp_path / "a.npz") as z:
        np.savez(tmp_path / "old.npz", **{k: z[k] for k in z.files if k not in ("seed", "shifted", "residual_floor")})
    np.testing.assert_array_equal(load_shear(tmp_path / "old.npz")["seed"], [1, 2])
    # the same command on the complete file prints the same table and computes nothing
    assert main(["shear", *NET, "-n", "2", "--csv", "-o", path]) == 0
    out = capsys.readouterr()
    assert out.out == plain and "2 networks already done" in out.err
    assert _rows(plain)[0] == list(COLUMNS)


def flaky(params, i):
    """Network 1 with a Newton allowed one iteration per step: a real failure."""
    if i != 1:
        return shear_result(params, i)
    opts = dataclasses.replace(SHEAR_OPTIONS, max_iter=1, max_cuts=0)
    return shear_run(params["L_over_lc"], params["box"], params["seed"] + i, np.asarray(params["strains"]),
                     options=opts, **params["keywords"])


def test_a_failing_network_is_counted_not_averaged(tmp_path, ref):
    from femnet.runs.runner import run_ensemble
    path = str(tmp_path / "fail.h5")
    store = run_ensemble(path, 3, params(), workers=1, progress=False, result=flaky, store_type=ShearStore)
    assert [r.status for r in store.results] == ["ok", "failed", "ok"]
    got = contents(path)
    with h5py.File(path, "r") as f:
        assert f.attrs["n_ok"] == 2 and json.loads(f.attrs["status_counts"]) == {"ok": 2, "failed": 1}
        assert "did not converge" in f["reason"].asstr()[1]
    assert np.all(got["iterations"][1] == -1)
    good = ref["network_stress"][[0, 2]]
    np.testing.assert_array_equal(got["network_stress"][[0, 2]], good)
    np.testing.assert_array_equal(got["table"][:, COLUMNS.index("stress")], good.mean(axis=0))
    np.testing.assert_array_equal(got["table"][:, COLUMNS.index("stress_se")],
                                  good.std(axis=0, ddof=1) / np.sqrt(2))


def test_kill9_then_resume_is_identical(tmp_path):
    n = 10
    args = ["shear", *NET, "-n", str(n), "--flush-interval", "0", "-q"]
    ref = str(tmp_path / "ref.h5")
    assert main(args + ["-o", ref]) == 0
    path = str(tmp_path / "killed.h5")
    cmd = [sys.executable, "-m", "femnet"] + args + ["-o", path]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    try:
        while time.time() - t0 < 60:
            time.sleep(0.02)
            if os.path.exists(path) and ShearStore.load(path).n_done >= 2:
                break
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    partial = ShearStore.load(path)
    assert 2 <= partial.n_done < n, "the run finished before it could be killed"
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    assert ShearStore.load(path).n_done == n
    assert_same(contents(path), contents(ref))


def test_a_second_writer_is_refused(tmp_path, capsys):
    path = str(tmp_path / "locked.h5")
    store = ShearStore(path, params())
    store.lock()
    try:
        assert main(["shear", *NET, "-n", "1", "-o", path]) == 2
    finally:
        store.unlock()
    err = capsys.readouterr().err.strip()
    assert err == f"femnet: error: {path} is being written by another femnet shear run"
    assert not os.path.exists(path)


@pytest.mark.parametrize("extra", [["--scheduler", "tcp://x:1"], ["--block", "2"], ["-q"],
                                   ["--flush-interval", "1"]])
def test_runner_options_need_an_h5_output(tmp_path, capsys, extra):
    out = str(tmp_path / "x.npz")
    assert main(["shear", *NET, "-n", "1", "-o", out, *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("femnet: error:") and "needs -o FILE.h5" in err
    assert len(err.strip().splitlines()) == 1
    assert not os.path.exists(out)


def test_other_parameters_on_an_existing_file_are_one_line_errors(tmp_path, capsys):
    path = str(tmp_path / "p.h5")
    assert main(["shear", *NET, "-n", "1", "-o", path, "-q"]) == 0
    capsys.readouterr()
    for change in (["--seed", "2"], ["--steps", "4"], ["--lambda-over-L", "0.3"]):
        argv = ["shear", *NET, "-n", "1", "-o", path] + change
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"femnet: error: {path} was made with ") and "\n" not in err
    with pytest.raises(Exception, match="not JSON"):
        make_shear_params(8.0, [2.1, 2.1], 1, STRAINS, options=SHEAR_OPTIONS)
