"""Bad input across every command: one line ``femnet: error: ...``, exit status 2, nothing written.

Also: the memory guard against measured networks, atomic writes, the npz and
results-file validators key by key, and two writers on one ensemble file.
"""

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from femnet.cli import main
from femnet.errors import FemnetError
from femnet.guard import available_bytes
from femnet.io.npz import load_network, load_solution, network_arrays, save_network


def femnet(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "femnet", *args], capture_output=True,
                          text=True, cwd=cwd)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A small network, its solution (npz + VTU) and a small ensemble results file."""
    d = tmp_path_factory.mktemp("good")
    net = str(d / "net.npz")
    assert main(["network", "--R", "0.5", "--seed", "2", "-o", net]) == 0
    sol, vtu = str(d / "sol.npz"), str(d / "sol.vtu")
    assert main(["solve", net, "--angle", "90", "-o", sol, "--vtu", vtu]) == 0
    h5 = str(d / "run.h5")
    assert main(["ensemble", "--R", "0.4", "-n", "3", "--workers", "1", "--radial-bins", "4",
                 "--angular-bins", "8", "--cart-bins", "4", "--batches", "2", "-q",
                 "-o", h5]) == 0
    (d / "afile").write_text("x")
    (d / "junk.npz").write_bytes(b"PK\x03\x04 not really a zip")
    return dict(dir=d, net=net, sol=sol, vtu=vtu, h5=h5, afile=str(d / "afile"),
                junk=str(d / "junk.npz"))


def one_line(capsys, argv):
    """Run ``femnet argv`` in-process: exit status 2 and one ``femnet: error:`` line."""
    capsys.readouterr()
    rc = main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, (argv, rc, err)
    assert len(lines) == 1 and lines[0].startswith("femnet: error: "), (argv, err)
    assert "Traceback" not in err
    return lines[0]


def corrupt_npz(src, dst, **changes):
    """Copy a femnet npz with keys replaced (``None`` deletes a key)."""
    with np.load(src, allow_pickle=False) as z:
        d = {k: z[k] for k in z.files}
    for k, v in changes.items():
        if v is None:
            d.pop(k)
        else:
            d[k] = v
    np.savez(dst, **d)
    return str(dst)


# -- the battery: (argv with {placeholders}, words the message must contain) -----------
BATTERY = [
    # network: the issue's cases and their relatives
    (["network", "--R", "1e9", "-o", "{out}/n.npz"], ["needs about", "--R"]),
    (["network", "--seed", "-5", "-o", "{out}/n.npz"], ["--seed", "non-negative integer"]),
    (["network", "--seed", "1.5", "-o", "{out}/n.npz"], ["--seed"]),
    (["network", "--seed", str(2 ** 63), "-o", "{out}/n.npz"], ["--seed", "2^63"]),
    (["network", "-o", "/nonexistent/dir/net.npz"], ["-o", "does not exist"]),
    (["network", "-o", "{afile}/net.npz"], ["-o", "not a directory"]),
    (["network", "-o", "{out}"], ["-o", "is a directory"]),
    (["network", "--L-over-lc", "1e9", "-o", "{out}/n.npz"], ["needs about", "L/l_c"]),
    (["network", "--L-over-lc", "nan", "-o", "{out}/n.npz"], ["--L-over-lc", "finite"]),
    (["network", "--L-over-lc", "2.5", "-o", "{out}/n.npz"], ["--L-over-lc", "> 3"]),
    (["network", "--lambda-over-L", "inf", "-o", "{out}/n.npz"], ["--lambda-over-L"]),
    (["network", "--l-b", "-1e-3", "-o", "{out}/n.npz"], ["--l-b", "positive"]),
    (["network", "--L", "0", "-o", "{out}/n.npz"], ["--L", "positive"]),
    (["network", "--min-segment", "-0.1", "-o", "{out}/n.npz"], ["--min-segment"]),
    (["network", "--R", "one", "-o", "{out}/n.npz"], ["--R", "'one'"]),
    # in range for argparse, absurd for the model: still named, still one line
    (["network", "--L-over-lc", "3.0000001", "-o", "{out}/n.npz"], ["--L-over-lc"]),
    (["network", "--l-b", "1e300", "-o", "{out}/n.npz"], ["--l-b", "kappa"]),
    (["network", "--lambda-over-L", "1e-300", "-o", "{out}/n.npz"], ["--lambda-over-L"]),
    (["network", "--L", "1e-300", "-o", "{out}/n.npz"], ["--L"]),
    (["bulk", "--L", "1e300", "-n", "1"], ["--L"]),
    # solve: arguments and files
    (["solve", "{net}", "--angle", "nan", "-o", "{out}/s.npz"], ["--angle", "finite"]),
    (["solve", "{net}", "--f", "0", "-o", "{out}/s.npz"], ["--f", "non-zero"]),
    (["solve", "{net}", "--load", "dipole", "--delta", "inf", "-o", "{out}/s.npz"], ["--delta"]),
    (["solve", "{net}", "--solver", "cholmod:foo=1", "-o", "{out}/s.npz"], ["--solver", "foo"]),
    (["solve", "{net}", "--solver", "amg:tol=-1", "-o", "{out}/s.npz"], ["--solver", "tol"]),
    (["solve", "{net}", "--solver", "amg:maxiter=1.5", "-o", "{out}/s.npz"], ["maxiter"]),
    (["solve", "{net}", "--solver", "mumps", "-o", "{out}/s.npz"], ["--solver", "'mumps'"]),
    (["solve", "{net}", "-o", "/nonexistent/s.npz"], ["-o", "does not exist"]),
    (["solve", "{net}", "-o", "{out}/s.npz", "--vtu", "{afile}/s.vtu"], ["--vtu"]),
    (["solve", "{junk}", "-o", "{out}/s.npz"], ["not a readable .npz"]),
    (["solve", "{sol}", "-o", "{out}/s.npz"], ["not a femnet-network file"]),
    (["solve", "{out}", "-o", "{out}/s.npz"], ["is a directory"]),
    # ensemble
    (["ensemble", "--R", "300", "-n", "10", "-o", "{out}/r.h5"],
     ["needs about", "--solver amg", "--scheduler"]),
    (["ensemble", "-n", "2", "--radial-bins", "1000000000", "-o", "{out}/r.h5"], ["needs"]),
    (["ensemble", "-n", "-1", "-o", "{out}/r.h5"], ["--networks"]),
    (["ensemble", "-n", "2", "--workers", "0", "-o", "{out}/r.h5"], ["--workers"]),
    (["ensemble", "-n", "2", "--flush-interval", "nan", "-o", "{out}/r.h5"], ["--flush-interval"]),
    (["ensemble", "-n", "2", "--block", "0", "-o", "{out}/r.h5"], ["--block"]),
    (["ensemble", "-n", "2", "--solver", "amg:tol=1e-6", "-o", "{out}/r.h5"], ["--solver"]),
    (["ensemble", "-n", "2", "--angular-bins", "2", "-o", "{out}/r.h5"], ["angular bins"]),
    (["ensemble", "-n", "2", "-o", "{net}"], ["not a readable HDF5"]),
    (["ensemble", "-n", "2", "-o", "/nonexistent/r.h5"], ["-o", "does not exist"]),
    # results readers
    (["modes", "{net}"], ["not a readable HDF5"]),
    (["modes", "{h5}", "--r-min", "-1"], ["--r-min"]),
    (["modes", "{h5}", "--r-min", "0.3", "--r-max", "0.2"], ["--r-min", "below --r-max"]),
    (["solve", "{net}", "--solver", "cholmod:tol=10", "-o", "{out}/s.npz"], ["tol", "(0, 1)"]),
    (["modes", "{out}/missing.h5"], ["no such results file"]),
    (["plot", "{h5}", "-o", "{afile}/figs"], ["-o", "not a directory"]),
    (["plot", "{net}", "-o", "{out}/figs"], ["not a readable HDF5"]),
    # continuum, bulk, bench, demo
    (["continuum", "--nu", "nan"], ["--nu", "finite"]),
    (["continuum", "--nu", "1.5"], ["Poisson ratio"]),
    (["continuum", "--rings", "0"], ["--rings"]),
    (["continuum", "--rings", "1000000"], ["needs about", "--rings"]),
    (["continuum", "--nr", "100000000000"], ["needs about", "--nr"]),
    (["continuum", "--mu", "-1"], ["--mu"]),
    (["continuum", "--R", "1e300"], ["--R"]),
    (["continuum", "--mu", "1e-300"], ["--mu"]),
    (["bulk", "--box", "1e4", "-n", "1"], ["needs about", "--box"]),
    (["bulk", "--box", "1.5", "-n", "1"], ["--box", "> 2"]),
    (["bulk", "--box", "nan", "-n", "1"], ["--box"]),
    (["bulk", "--box", "3", "3", "3", "-n", "1"], ["--box"]),
    (["bulk", "-n", "0"], ["-n"]),
    (["bulk", "--seed", "-1"], ["--seed"]),
    (["bulk", "--L-over-lc", "1", "-n", "1"], ["--L-over-lc"]),
    (["bulk", "-n", "1", "-o", "/nonexistent/b.csv"], ["-o", "does not exist"]),
    (["bench", "--R", "0"], ["--R"]),
    (["bench", "-n", "0"], ["-n"]),
    (["bench", "pipeline", "--R", "1e5"], ["needs about", "--R"]),
    (["bench", "nonsense"], ["unknown benchmark"]),
    (["demo", "--seed", "-1", "-o", "{out}/d.png"], ["--seed"]),
    (["demo", "-o", "/nonexistent/d.png"], ["-o", "does not exist"]),
    # usage errors of argparse itself: the same one-line form
    (["network", "--no-such-option"], ["unrecognized arguments"]),
    (["solve"], ["required"]),
    (["nonsense"], ["invalid choice"]),
]


@pytest.mark.parametrize("argv,words", BATTERY, ids=[" ".join(a[:3]) for a, _ in BATTERY])
def test_battery_refused_in_one_line_nothing_written(files, tmp_path, capsys, argv, words):
    out = tmp_path / "out"
    out.mkdir()
    subs = dict(out=str(out), **{k: str(v) for k, v in files.items()})
    argv = [a.format(**subs) for a in argv]
    if "needs about" in words and available_bytes() is None:
        pytest.skip("no /proc/meminfo: the memory guard cannot know the available memory")
    before = sorted(os.listdir(files["dir"]))
    line = one_line(capsys, argv)
    for w in words:
        assert w in line, (line, w)
    assert os.listdir(out) == [], "a refused command left a file behind"
    assert sorted(os.listdir(files["dir"])) == before


@pytest.mark.parametrize("argv", [
    ["network", "--R", "1e9"], ["network", "--seed", "-5"],
    ["network", "-o", "/nonexistent/dir/net.npz"], ["network", "--L-over-lc", "1e9"],
    ["bulk", "--box", "1e4"], ["ensemble", "--R", "300", "-n", "100", "-o", "r.h5"],
])
def test_issue_cases_in_a_real_process(tmp_path, argv):
    """The commands of the issue, as a user types them: no traceback, status 2, no file."""
    r = femnet(*argv, cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("femnet: error: "), r.stderr
    assert os.listdir(tmp_path) == []


# -- npz validation, key by key -----------------------------------------------------------
def _net_cases(net):
    n, m = len(net["points"]), len(net["segments"])
    return {
        "segments wrong shape": (dict(segments=net["segments"][:, :1]), "'segments'", "shape"),
        "segments float": (dict(segments=net["segments"].astype(float)), "'segments'", "integer"),
        "segments out of range": (dict(segments=net["segments"] + n), "'segments'", "indices"),
        "negative segment index": (dict(segments=net["segments"] - n), "'segments'", "indices"),
        "points nan": (dict(points=np.where(np.arange(n)[:, None] == 3, np.nan, net["points"])),
                       "'points'", "finite"),
        "points 3 columns": (dict(points=np.zeros((n, 3))), "'points'", "shape"),
        "points text": (dict(points=np.array(["a"] * n)), "'points'", "float"),
        "negative kappa": (dict(kappa=np.array(-1.0)), "'kappa'", "positive"),
        "zero mu": (dict(mu=np.array(0.0)), "'mu'", "positive"),
        "kappa array": (dict(kappa=np.ones(3)), "'kappa'", "number"),
        "missing segments": (dict(segments=None), "missing key 'segments'", ""),
        "filament short": (dict(filament=net["filament"][:-1]), "'filament'", f"shape ({m})"),
        "filament out of range": (dict(filament=net["filament"] + 10 ** 6), "'filament'",
                                  "indices"),
        "boundary int": (dict(boundary=net["boundary"].astype(np.int64)), "'boundary'", "bool"),
        "origin out of range": (dict(origin=np.array(n + 5)), "'origin'", "node index"),
        "origin float": (dict(origin=np.array(1.5)), "'origin'", "integer"),
        "origin_filaments 3": (dict(origin_filaments=np.array([0, 1, 2])), "'origin_filaments'",
                               "shape"),
        "R nan for a disc": (dict(R=np.array(np.nan)), "'R'", "disc"),
        "zero-length segment": (dict(points=np.zeros((n, 2))), "'segments'", "positive length"),
        "wrong format": (dict(format=np.array("femnet-solution")), "not a femnet-network", ""),
        "format as number": (dict(format=np.array(3)), "not a femnet-network", ""),
    }


def test_network_loader_names_each_bad_key(files, tmp_path):
    with np.load(files["net"], allow_pickle=False) as z:
        good = {k: z[k] for k in z.files}
    for name, (change, key, what) in _net_cases(good).items():
        p = corrupt_npz(files["net"], tmp_path / "bad.npz", **change)
        with pytest.raises(FemnetError) as e:
            load_network(p)
        msg = str(e.value)
        assert key in msg and what in msg, (name, msg)
        assert "\n" not in msg


def test_solution_loader_checks_fields(files, tmp_path):
    net, sol = load_solution(files["sol"])
    n, m = net.n_nodes, net.n_segments
    for change, key in ((dict(displacement=np.zeros((n - 1, 2))), "'displacement'"),
                        (dict(displacement=np.full((n, 2), np.inf)), "'displacement'"),
                        (dict(stretch_energy=np.zeros((m, 2))), "'stretch_energy'"),
                        (dict(axial_force=np.zeros(m + 1)), "'axial_force'"),
                        (dict(load=np.array("{not json")), "'load'"),
                        (dict(load=np.array("[1, 2]")), "'load'"),
                        (dict(load=None), "'load'"),
                        (dict(source=None), "'source'"),
                        (dict(source=np.array("{not json")), "'source'"),
                        (dict(source=np.array('{"kind": "network"}')), "'source'"),
                        (dict(applied_force=np.zeros((n, 3))), "'applied_force'")):
        p = corrupt_npz(files["sol"], tmp_path / "bad.npz", **change)
        with pytest.raises(FemnetError, match=key):
            load_solution(p)
    # an axial_force of the right shape is accepted and returned
    p = corrupt_npz(files["sol"], tmp_path / "ok.npz", axial_force=np.linspace(-1, 1, m))
    assert load_solution(p)[1]["axial_force"].shape == (m,)


def test_pickled_and_npy_files_are_data_not_code(tmp_path):
    np.save(tmp_path / "a.npy", np.arange(3))
    np.savez(tmp_path / "obj.npz", format=np.array("femnet-network"),
             points=np.array([{"evil": 1}], dtype=object))
    for p in ("a.npy", "obj.npz"):
        with pytest.raises(FemnetError):
            load_network(tmp_path / p)


def test_cli_solve_on_corrupt_networks(files, tmp_path, capsys):
    """The issue's solve cases: each a one-line error naming the key, not a misleading verdict."""
    with np.load(files["net"], allow_pickle=False) as z:
        good = {k: z[k] for k in z.files}
    n = len(good["points"])
    for change, key in ((dict(segments=good["segments"][:, :1]), "'segments'"),
                        (dict(segments=good["segments"].astype(float)), "'segments'"),
                        (dict(points=np.full((n, 2), np.nan)), "'points'"),
                        (dict(kappa=np.array(-2.0)), "'kappa'")):
        p = corrupt_npz(files["net"], tmp_path / "bad.npz", **change)
        line = one_line(capsys, ["solve", p, "-o", str(tmp_path / "s.npz")])
        assert key in line and "floppy" not in line and "stiffness" not in line, line
    assert not (tmp_path / "s.npz").exists()


# -- results files ------------------------------------------------------------------------
def _copy_h5(src, dst, edit):
    import shutil

    import h5py
    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        edit(f)
    return str(dst)


def test_results_loader_names_what_is_wrong(files, tmp_path):
    from femnet.ensemble.store import Store

    def set_attr(k, v):
        return lambda f: f.attrs.__setitem__(k, v)

    def replace(name, data):
        def edit(f):
            del f[name]
            f[name] = data
        return edit

    cases = [
        (lambda f: f.__delitem__("polar"), "missing polar"),
        (lambda f: (f.__delitem__("cart"), f.create_group("cart")), "missing cart"),
        (replace("polar", np.zeros((2, 4, 8, 1))), "dataset 'polar'"),
        (replace("energy", np.array(["a", "b"], dtype="S1")), "dataset 'energy'"),
        (replace("cart", np.full(f_shape(files["h5"], "cart"), np.nan)), "nan/inf"),
        (set_attr("nr", 10 ** 9), "dataset 'polar'"),          # refused before allocating
        (set_attr("nr", -3), "attribute 'nr'"),
        (set_attr("R", "big"), "attribute 'R'"),
        (set_attr("L_over_lc", 2.0), "attribute 'L_over_lc'"),
        (set_attr("stiffness_kind", "kappa"), "stiffness_kind"),
        (lambda f: f.attrs.__delitem__("n_done"), "missing n_done"),
        (set_attr("n_done", -1), "inconsistent"),
        (replace("fail_index", np.array([0, 0])), "inconsistent"),
        (set_attr("format", "femnet-other"), "not a femnet ensemble file"),
    ]
    assert Store.load(files["h5"]).n_done == 3
    for edit, words in cases:
        p = _copy_h5(files["h5"], tmp_path / "bad.h5", edit)
        with pytest.raises(FemnetError, match="damaged femnet ensemble file: .*checksum mismatch"):
            Store.load(p)
        # the checks a file without the checksum (written before it existed) gets
        p = _copy_h5(files["h5"], tmp_path / "bad.h5", lambda f: (edit(f), f.attrs.__delitem__("checksum")))
        with pytest.raises(FemnetError) as e:
            Store.load(p)
        assert words in str(e.value), (words, str(e.value))
    # truncated file
    raw = open(files["h5"], "rb").read()
    (tmp_path / "cut.h5").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(FemnetError):
        Store.load(tmp_path / "cut.h5")


def f_shape(path, name):
    import h5py
    with h5py.File(path, "r") as f:
        return f[name].shape


# -- two writers ----------------------------------------------------------------------------
ENS = ["ensemble", "--L-over-lc", "29.1", "--lambda-over-L", "0.191", "--R", "0.4",
       "--radial-bins", "4", "--angular-bins", "8", "--cart-bins", "4", "--batches", "4",
       "--seed", "9", "--workers", "1", "-q"]


def test_second_writer_refused_first_finishes_intact(tmp_path):
    from femnet.ensemble.store import Store
    n = 250    # seconds of work with a save after every network: the second starts long before
    path = str(tmp_path / "run.h5")
    first = subprocess.Popen([sys.executable, "-m", "femnet", *ENS, "-n", str(n),
                              "--flush-interval", "0", "-o", path],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while not os.path.exists(path) and time.monotonic() - t0 < 120 and first.poll() is None:
            time.sleep(0.01)
        second = femnet(*ENS, "-n", str(n), "--flush-interval", "0", "-o", path)
        still_running = first.poll() is None
    finally:
        out, err = first.communicate(timeout=300)
    assert still_running, "the first writer finished before the second started"
    assert second.returncode == 2 and "Traceback" not in second.stderr
    lines = second.stderr.strip().splitlines()
    assert lines == [f"femnet: error: {path} is being written by another femnet ensemble run"]
    assert first.returncode == 0, err
    a = Store.load(path)
    assert a.n_done == n
    # intact: identical to the same ensemble run alone
    ref = str(tmp_path / "ref.h5")
    assert main(ENS + ["-n", str(n), "-o", ref]) == 0
    b = Store.load(ref)
    for k in ("polar", "energy", "scalars", "cart"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert a.fail_index == b.fail_index


# -- memory guard ---------------------------------------------------------------------------
@pytest.mark.parametrize("L_over_lc,R", [(10, 1.0), (29.1, 1.0), (29.1, 2.0), (60, 1.0)])
def test_dof_estimate_against_measured_networks(L_over_lc, R):
    """The estimate is an upper bound within 40 % of the measured dofs (seed-averaged)."""
    from femnet.frame.dofs import make_dofs
    from femnet.guard import disc_dofs
    from femnet.network import make_disc_network
    measured = np.mean([make_dofs(make_disc_network(L_over_lc, R=R, seed=s, lam=0.191)).n_dof
                        for s in range(3)])
    est = disc_dofs(L_over_lc, R)
    assert measured <= est <= 1.4 * measured, (measured, est)


def test_memory_fit_matches_the_scaling_table():
    """docs/performance.md 'Scaling with R': peak RSS of single networks, R = 1..10 L."""
    from femnet.guard import solver_bytes
    table = {6649: 101e6, 30100: 147e6, 69505: 233e6, 198480: 519e6, 386326: 955e6,
             779258: 1840e6}
    for dofs, rss in table.items():
        assert rss <= solver_bytes(dofs) <= 1.15 * rss, (dofs, solver_bytes(dofs), rss)
    assert solver_bytes(1e6, "amg") < solver_bytes(1e6, "cholmod")


def test_check_memory_refuses_warns_and_passes():
    from femnet.guard import check_memory, solver_bytes
    need = solver_bytes(1e5)
    msgs = []
    assert check_memory(1e5, available=4 * need, warn=msgs.append) == need and not msgs
    check_memory(1e5, available=1.5 * need, warn=msgs.append)
    assert len(msgs) == 1 and "more than half" in msgs[0] and msgs[0].startswith("femnet: warning")
    with pytest.raises(FemnetError) as e:
        check_memory(1e5, copies=4, available=2 * need, what="the test run")
    msg = str(e.value)
    for w in ("the test run", "1e+05 dofs", "fewer workers", "solver amg", "via scheduler"):
        assert w in msg and "--" not in msg, msg      # the library names its arguments
    from femnet.cli.common import FLAGS
    for w in ("fewer --workers", "--solver amg", "--scheduler"):   # the CLI words them as its flags
        assert w in e.value.worded(FLAGS), e.value.worded(FLAGS)
    with pytest.raises(FemnetError) as e:
        check_memory(1e5, solver="amg", available=1e6)
    assert "solver amg" not in str(e.value)


def test_guard_in_solve_warns_then_refuses(files, capsys, monkeypatch, tmp_path):
    """Above half of the available memory: one warning line and the run goes on;
    above all of it: refused before solving, no output file."""
    import femnet.guard as guard
    from femnet.frame.dofs import make_dofs
    need = guard.solver_bytes(make_dofs(load_network(files["net"])).n_dof)
    out = tmp_path / "s.npz"
    monkeypatch.setattr(guard, "available_bytes", lambda: 1.5 * need)
    capsys.readouterr()
    assert main(["solve", files["net"], "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.count("femnet: warning:") == 1 and "more than half" in err, err
    out.unlink()
    monkeypatch.setattr(guard, "available_bytes", lambda: 0.9 * need)
    line = one_line(capsys, ["solve", files["net"], "-o", str(out)])
    assert "needs about" in line and "--solver amg" in line
    assert not out.exists()


def test_available_bytes_reads_meminfo():
    from femnet.guard import available_bytes
    a = available_bytes()
    if os.path.exists("/proc/meminfo"):
        assert a is not None and a > 1e7


# -- atomic writes --------------------------------------------------------------------------
def test_atomic_write_keeps_old_file_on_failure(tmp_path):
    from femnet.io.atomic import atomic_open, atomic_path
    p = tmp_path / "out.csv"
    p.write_text("old\n")
    with pytest.raises(RuntimeError):
        with atomic_open(p, "w") as fh:
            fh.write("half")
            raise RuntimeError("killed")
    assert p.read_text() == "old\n" and os.listdir(tmp_path) == ["out.csv"]
    with atomic_path(p) as tmp:
        assert os.path.dirname(tmp) == str(tmp_path) and tmp.endswith(".csv")
        open(tmp, "w").write("new\n")
    assert p.read_text() == "new\n" and os.listdir(tmp_path) == ["out.csv"]
    mask = os.umask(0o022)
    os.umask(mask)
    assert p.stat().st_mode & 0o777 == 0o666 & ~mask


def test_npz_written_under_exactly_the_given_name(tmp_path, ref_net):
    save_network(tmp_path / "net.data", ref_net)
    assert os.listdir(tmp_path) == ["net.data"]
    assert load_network(tmp_path / "net.data").n_nodes == ref_net.n_nodes
    assert set(network_arrays(ref_net)) <= set(np.load(tmp_path / "net.data").files)


def test_failed_writer_leaves_nothing(tmp_path, ref_net, monkeypatch):
    """A writer that dies mid-way (here: savez raising) leaves no file, old or temporary."""
    import femnet.io.npz as npz

    def boom(*a, **k):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(npz.np, "savez_compressed", boom)
    with pytest.raises(OSError):
        save_network(tmp_path / "net.npz", ref_net)
    assert os.listdir(tmp_path) == []


def test_oserror_is_one_line(tmp_path, capsys, monkeypatch):
    """The last-resort I/O handler: one line naming the file, status 2."""
    import femnet.io.npz as npz

    def boom(*a, **k):
        raise OSError(28, "No space left on device", str(tmp_path / "n.npz"))
    monkeypatch.setattr(npz.np, "savez_compressed", boom)
    line = one_line(capsys, ["network", "--R", "0.4", "-o", str(tmp_path / "n.npz")])
    assert "No space left on device" in line and "n.npz" in line
    assert os.listdir(tmp_path) == []


def test_json_of_load_roundtrip(files):
    net, sol = load_solution(files["sol"])
    assert json.loads(json.dumps(sol["load"]))["load"] == "monopole"
