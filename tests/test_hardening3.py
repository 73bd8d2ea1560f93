"""Hardening III (issue 35): no damaged file reused, no option ignored, nothing left behind.

Each refusal: one line ``femnet: error: ...`` naming the argument, key or file, exit
status 2, nothing written.  Commands run in-process unless a resource limit needs a
process of its own.
"""

import os
import shutil

import h5py
import numpy as np
import pytest

from femnet.cli import main
from femnet.errors import FemnetError
from femnet.ensemble.store import Store
from femnet.greens.runner import make_greens_params, run_greens
from tests.test_hardening import one_line

#: the tiny 3D greens run of tests/test_greens3d.py (one network ~1 s)
G3 = dict(L_over_lc=5, box=2.1, n_sources=2, seed=2, lam=0.2, dim=3, nr=6, nt=4)
G3_CLI = ["greens", "--dim", "3", "--L-over-lc", "5", "--lambda-over-L", "0.2", "--box", "2.1",
          "--sources", "2", "--seed", "2", "--workers", "1", "-q"]
#: the tiny shear run of tests/test_shear_store.py (~0.5 s per network)
SHEAR = ["shear", "--L-over-lc", "8", "--lambda-over-L", "0.191", "--box", "2.1", "--seed", "1",
         "--strain-max", "0.1", "--steps", "3", "--log-from", "1e-3", "--workers", "1", "-q"]
OLD_GREENS3D = os.path.join(os.path.dirname(__file__), "data", "greens3d_v1.h5")


# -- damaged resume files ------------------------------------------------------------------------
def _edit(path, fn):
    with h5py.File(path, "a") as f:
        fn(f)


def test_damaged_greens3d_file_is_refused_not_resumed(tmp_path, capsys):
    """A greens 3D file whose networks-done count or sums were edited is refused on resume
    and on reading (before: resumed with rc 0, networks counted twice or claimed without data)."""
    good = str(tmp_path / "good.h5")
    run_greens(good, 1, make_greens_params(**G3), workers=1, progress=False)
    assert Store.load(good).n_done == 1
    edits = {"n_done": lambda f: f.attrs.__setitem__("n_done", 2),
             "n_ok": lambda f: f.attrs.__setitem__("n_ok", 0),
             "shell": lambda f: f["shell"].__setitem__((0, 0, 0, 0), f["shell"][0, 0, 0, 0] + 1)}
    for name, edit in edits.items():
        bad = str(tmp_path / f"{name}.h5")
        shutil.copy(good, bad)
        _edit(bad, edit)
        before = open(bad, "rb").read()
        line = one_line(capsys, [*G3_CLI, "-n", "3", "-o", bad])
        assert f"{bad}: damaged femnet ensemble file" in line and "checksum" in line, line
        assert open(bad, "rb").read() == before                         # left as it was
        one_line(capsys, ["modes", bad])
    # the file as written resumes
    assert main([*G3_CLI, "-n", "2", "-o", good]) == 0
    assert Store.load(good).n_done == 2
    # a file written before the checksum existed keeps reading and resuming (and gains one)
    old = str(tmp_path / "old.h5")
    shutil.copy(OLD_GREENS3D, old)
    with h5py.File(old, "r") as f:
        assert "checksum" not in f.attrs
    assert Store.load(old).n_done == 1
    assert main(["modes", old]) == 0
    s = run_greens(old, 1, make_greens_params(**dict(G3, seed=1, n_batches=2, rod_count=None)),
                   progress=False)
    assert s.n_done == 1
    with h5py.File(old, "r") as f:
        assert f.attrs["checksum"].startswith("sha256:")


def test_damaged_shear_file_is_refused_not_resumed(tmp_path, capsys):
    good = str(tmp_path / "good.h5")
    assert main([*SHEAR, "-n", "1", "-o", good]) == 0
    capsys.readouterr()
    edits = {"curve": lambda f: f["network_stress"].__setitem__((0, 1), 5.0),
             "table": lambda f: f["table"].__setitem__((1, 1), 5.0),
             "n_ok": lambda f: f.attrs.__setitem__("n_ok", 0)}
    for name, edit in edits.items():
        bad = str(tmp_path / f"{name}.h5")
        shutil.copy(good, bad)
        _edit(bad, edit)
        line = one_line(capsys, [*SHEAR, "-n", "2", "-o", bad])
        assert f"{bad}: damaged femnet shear file" in line and "checksum" in line, line
    assert main([*SHEAR, "-n", "1", "-o", good]) == 0             # the file as written
    # a file without the checksum (as written before it existed) reads
    _edit(good, lambda f: f.attrs.__delitem__("checksum"))
    assert main([*SHEAR, "-n", "1", "-o", good]) == 0


# -- a full disk (file-size limit), an unreachable scheduler -------------------------------------
def _limited(argv, cwd, limit):
    """``python -m femnet argv`` in ``cwd`` with files limited to ``limit`` bytes (RLIMIT_FSIZE)."""
    import resource
    import subprocess
    import sys

    def cap():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return subprocess.run([sys.executable, "-m", "femnet", *argv], cwd=cwd, capture_output=True,
                          text=True, preexec_fn=cap, env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"},
                          timeout=300)


@pytest.mark.parametrize("argv, out", [(G3_CLI, "g3.h5"), (SHEAR, "s.h5")])
def test_full_disk_is_one_line_and_leaves_nothing(tmp_path, argv, out):
    """Files limited to 4 kB (before: an h5py traceback or a segmentation fault, PATH.tmp and
    PATH.lock left): one error line naming the file and the reason, exit status 2, nothing
    left; a file already there is kept as it was."""
    r = _limited([*argv, "-n", "1", "-o", out], tmp_path, 4000)
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    assert r.stderr.strip().splitlines() == [f"femnet: error: {out}: cannot be written (File too large); "
                                             "nothing written"], r.stderr[-2000:]
    assert os.listdir(tmp_path) == []
    assert main([*argv, "-n", "1", "-o", str(tmp_path / out)]) == 0
    before = (tmp_path / out).read_bytes()
    r = _limited([*argv, "-n", "2", "-o", out], tmp_path, 4000)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert r.stderr.strip().splitlines()[-1] == (f"femnet: error: {out}: cannot be written (File too large); "
                                                 "the file as it was is kept")
    assert sorted(os.listdir(tmp_path)) == [out, out + ".lock"]
    assert (tmp_path / out).read_bytes() == before


def test_unreachable_scheduler_leaves_no_file_nor_lock(tmp_path, capsys, monkeypatch):
    """A scheduler that cannot be reached (distributed's Client gives up; here at once):
    one line naming it, and neither the results file nor its lock is left (before: a file
    with no network and PATH.lock)."""
    distributed = pytest.importorskip("distributed")

    def unreachable(address, timeout=None):
        raise OSError(f"Timed out trying to connect to {address} after {timeout} s")
    monkeypatch.setattr(distributed, "Client", unreachable)
    for cmd in (G3_CLI, SHEAR):
        i = cmd.index("--workers")
        cmd = cmd[:i] + cmd[i + 2:]
        out = str(tmp_path / "r.h5")
        line = one_line(capsys, [*cmd, "-n", "1", "--scheduler", "tcp://127.0.0.1:9", "-o", out])
        assert "cannot connect to Dask scheduler tcp://127.0.0.1:9" in line
        assert os.listdir(tmp_path) == []


# -- outputs left behind: absurd source counts -------------------------------------------------
def test_absurd_source_counts_refused_up_front_or_named_and_nothing_left(tmp_path, capsys):
    """More sources than a network can have crosslinks: refused before any work naming
    --sources and the estimate (before: a file with no usable network, blaming the solve);
    a count the estimate lets through but a network cannot supply: the network's own
    reason, and a new file with no usable network is not left behind."""
    out = str(tmp_path / "g.h5")
    two = ["greens", "--L-over-lc", "10", "--box", "2.5", "-n", "1", "--workers", "1", "-q", "-o", out]
    line = one_line(capsys, [*two, "--sources", "100000"])
    assert "argument --sources: 100000 sources per network" in line and "about 381 crosslinks" in line
    line = one_line(capsys, [*G3_CLI, "-n", "1", "--sources", str(10 ** 6), "-o", out])
    assert "argument --sources: 1000000 sources per network" in line
    assert os.listdir(tmp_path) == []
    line = one_line(capsys, [*two, "--sources", "700"])
    assert "network 0: network has 378 crosslinks, fewer than the 700 sources asked for" in line
    line = one_line(capsys, [*G3_CLI, "-n", "1", "--sources", "5000", "-o", out])
    assert "(solve: 1); network 0: network has 2465 crosslinks, fewer than the 5000 sources" in line
    assert os.listdir(tmp_path) == []


def test_greens3d_counts_its_source_samples(tmp_path, capsys):
    """The summary line counts sources, not networks (before: "1 source samples" for 5)."""
    out = str(tmp_path / "g.h5")
    argv = [a for a in G3_CLI if a != "-q"]
    i = argv.index("--sources")
    assert main([*argv[:i], "--sources", "5", *argv[i + 2:], "-n", "1", "-o", out]) == 0
    assert "g.h5: 1 networks done, 1 used, 5 source samples" in capsys.readouterr().err


# -- the wrong diagnosis -----------------------------------------------------------------------
def test_resuming_shear_with_other_segment_elements_names_it(tmp_path, capsys):
    """An ``auto`` file (which records tension_tol) resumed with --segment-elements 4: the
    refusal names segment_elements (before: tension_tol, not an option of the command)."""
    out = str(tmp_path / "s.h5")
    assert main([*SHEAR, "-n", "1", "-o", out]) == 0
    line = one_line(capsys, [*SHEAR, "-n", "2", "--segment-elements", "4", "-o", out])
    assert "was made with segment_elements = 'auto', not 4" in line and "tension_tol" not in line, line


# -- options accepted and ignored --------------------------------------------------------------
@pytest.mark.parametrize("argv, words", [
    (["--dim", "3", "--cells", "3"], "--cells needs --lattice"),
    (["--dim", "3", "--bond-p", "0.5"], "--bond-p needs --lattice"),
    (["--cells", "3"], "--cells needs --lattice"),
    (["--dim", "3", "--lattice", "sc", "--L-over-lc", "6"], "--L-over-lc applies to random rods, not --lattice"),
    (["--dim", "3", "--lattice", "fcc", "--lambda-over-L", "0.2"], "--lambda-over-L applies to random rods"),
    (["--dim", "3", "--lattice", "sc", "--min-segment", "0.1"], "--min-segment applies to random rods"),
    (["--lattice", "sc"], "--lattice needs --dim 3")])
def test_network_dim3_refuses_options_it_would_ignore(tmp_path, capsys, argv, words):
    """Before: generated, the option ignored."""
    line = one_line(capsys, ["network", *argv, "-o", str(tmp_path / "n.npz")])
    assert words in line, line
    assert os.listdir(tmp_path) == []


# -- 3D fibre tables: duplicates and overlaps --------------------------------------------------
#: three rods through the unit cube's diagonals, joined by a fourth (crosslinked within 0.02)
CUBE = "0,1,0,1,0,1\n0,0,1,1,1,0\n1,0,0,0,1,1\n"


@pytest.mark.parametrize("extra, words", [
    ("0,0,0,1,1,1\n0,0,0,1,1,1\n", "fibre on line 4 lies along fibre on line 5 over its whole length"),
    ("0,0,0,1,1,1\n0.2,0.2,0.2,0.6,0.6,0.6\n", "fibre on line 5 lies along fibre on line 4 over its whole"),
    ("0,0,0,1,1,1\n1,1,1,0,0,0\n", "lies along"),                       # listed twice, reversed
])
def test_3d_table_duplicate_or_covered_rod_refused(tmp_path, capsys, extra, words):
    """As in 2D (before: accepted without a word, one crosslink joining the copies)."""
    src = tmp_path / "rods.csv"
    src.write_text(CUBE + extra)
    out = tmp_path / "out"
    out.mkdir()
    line = one_line(capsys, ["problem", "--fibres", str(src), "--capture", "0.02", "--keep-ends",
                             "-o", str(out / "p.json")])
    assert words in line, line
    assert os.listdir(out) == []


def test_3d_table_partial_overlaps_noted_and_counted(tmp_path, capsys):
    from femnet.io.fibres import read_fibres
    from femnet.problem.fibres3d import problem_from_fibres3d
    src = tmp_path / "rods.csv"
    src.write_text(CUBE + "0,0,0,1,1,1\n0.5,0.5,0.5,1.5,1.5,1.5\n1,1,1,2,0,2\n")
    assert main(["problem", "--fibres", str(src), "--capture", "0.02", "--keep-ends",
                 "-o", str(tmp_path / "p.json")]) == 0
    assert "note: 1 pairs of fibres run along one another over part of their length" \
        in capsys.readouterr().out
    prob = problem_from_fibres3d(read_fibres(src, dim=3), 0.02, keep_ends=True)
    assert prob.metadata["n_overlapping_fibre_pairs"] == 1
    # periodic: an overlap through the box faces counts too; apart, nothing is counted
    rows = [[0.1, 0.1, 0.1, 1.1, 1.1, 1.1], [1.5, 1.5, 1.5, 2.2, 2.2, 2.2], [0.1, 1.3, 0.4, 1.6, 0.2, 1.1]]
    lines = [np.reshape(r, (2, 3)) for r in rows]
    box = [5.0, 5.0, 5.0]
    assert problem_from_fibres3d(lines, 0.02, keep_ends=True, box=box).metadata[
        "n_overlapping_fibre_pairs"] == 0
    lines[1] = np.array([[5.6] * 3, [6.3] * 3])       # its image runs along the first rod
    assert problem_from_fibres3d(lines, 0.02, keep_ends=True, box=box).metadata[
        "n_overlapping_fibre_pairs"] == 1


# -- a generated network written as a problem file is the same network --------------------------
def _network(kind):
    from femnet.network import fcc, make_disc_network, make_rod_network, simple_cubic
    from femnet.network.lattice3d import Welded
    from femnet.network.periodic import make_periodic_network
    # min_segment 0.1 l_c (rods 0.2): with segments ~1e-4 l_c long the tensor pipeline's own
    # precision is ~1e-7 (measured: its CHOLMOD and SuperLU tensors differ as much), rods at 0.1
    # 1e-12 to 4e-12; rods welded (hinged random rods need the backbone pruning to be rigid)
    return {"disc": lambda: make_disc_network(29.1, R=1.0, seed=5, lam=0.191),
            "periodic 2D": lambda: make_periodic_network(12, 2.5, 3, l_b=0.05, min_segment=0.1),
            "rods": lambda: Welded(make_rod_network(4, [2.05] * 3, 1, lam=0.2, crosslink="midpoint",
                                                    min_segment=0.2)),
            "SC": lambda: simple_cubic(3, l_b=0.1),
            "FCC": lambda: fcc(2, l_b=0.1),
            "diluted FCC": lambda: fcc(3, l_b=0.05, p=0.8, seed=1)}[kind]()


@pytest.mark.parametrize("kind", ["disc", "periodic 2D", "rods", "SC", "FCC", "diluted FCC"])
def test_network_as_problem_file_is_the_same_network(tmp_path, kind):
    """``network_to_problem`` written and read back, solved by ``femnet.problem.solve``: the
    disc's point-force response and a periodic network's energy under every unit strain
    (its own elastic tensor, ``1/2 V C_kk``) to 1e-12; one fibre per filament.  Before, the
    lattices' filaments, listed out of chain order and wrapping the box, were cut into
    several fibres (a hinge at every cut: SC 3^3 27 -> 63 fibres, FCC 2^3 C66 off)."""
    from femnet.bulk.tensor import elastic_tensor
    from femnet.problem import Problem, solve
    from femnet.problem.convert import network_to_problem
    net = _network(kind)
    path = tmp_path / "p.json"
    if kind == "disc":
        from femnet.frame.response import solve as solve_frame
        (ref,) = solve_frame(net, [("monopole", {"angle": 30})])
        network_to_problem(net, force=ref.load.force[net.origin]).write(path)
        s = solve(Problem.read(path))
        assert np.abs(s.displacement - ref.displacement).max() <= 1e-12 * np.abs(ref.displacement).max()
        return
    network_to_problem(net).write(path)
    prob = Problem.read(path)
    assert prob.n_fibres == len(np.unique(net.filament))
    C = elastic_tensor(net).C
    dim = net.points.shape[1]
    pairs = [(0, 0), (1, 1), (0, 1)] if dim == 2 else [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]
    got, want = [], []
    for k, (i, j) in enumerate(pairs):
        eps = np.zeros((dim, dim))
        eps[i, j] = eps[j, i] = 0.01 if i == j else 0.005         # Voigt component k = 0.01
        prob.strain = eps
        got.append(solve(prob).energy)
        want.append(0.5 * np.prod(net.box) * 1e-4 * C[k, k])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * max(want))


def test_cli_fcc_lattice_as_problem_keeps_its_fibres(tmp_path, capsys):
    """The issue's case through the command line: an FCC lattice's fibres stay its fibres."""
    import json
    net, prob = str(tmp_path / "n.npz"), str(tmp_path / "p.json")
    assert main(["network", "--dim", "3", "--lattice", "fcc", "--cells", "2", "--bond-p", "0.9",
                 "--seed", "1", "-o", net]) == 0
    fibres = int(capsys.readouterr().out.split(" fibres;")[0].split()[-1])
    assert main(["problem", "--network", net, "-o", prob]) == 0
    assert len(json.loads(open(prob).read())["fibres"]) == fibres


# -- a newcomer's first hour ---------------------------------------------------------------------
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
README = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()


def test_readme_python_runs_as_written_in_an_empty_folder(tmp_path):
    """Before: it read problem.json, which nothing in the README makes."""
    import re
    import subprocess
    import sys
    code = "\n".join(re.findall(r"```python\n(.*?)```", README, re.S))
    assert "Problem.read" in code
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert sorted(os.listdir(tmp_path)) == ["problem.json"]


def test_readme_says_where_the_demo_writes_and_git_ignores_it():
    """The README's demo lines name the file ``femnet demo`` writes (before: docs/figures/demo.png
    in one place), and that file is ignored by git (before: shown as untracked after the
    README's first command)."""
    import re
    import shutil
    import subprocess
    from femnet.cli import build_parser
    default = build_parser().parse_args(["demo"]).output
    lines = [ln for ln in README.splitlines() if re.search(r"femnet demo\b", ln) and "#" in ln]
    assert lines and all(default in ln for ln in lines), lines
    assert "docs/figures/demo.png" not in " ".join(lines)
    if shutil.which("git") is None or not os.path.isdir(os.path.join(ROOT, ".git")) and \
            not os.path.isfile(os.path.join(ROOT, ".git")):
        pytest.skip("not a git checkout")
    assert subprocess.run(["git", "check-ignore", "-q", default], cwd=ROOT).returncode == 0


def test_example_07_tiny_run_is_tiny():
    """The docstring's "tiny" command draws 2-3 networks per ensemble and 2 per bulk point
    (measured: every figure in 30 s; before: --scale 0.01, 100 networks per R = L ensemble)."""
    import importlib.util
    import re
    path = os.path.join(ROOT, "examples", "07_reproduce_paper.py")
    spec = importlib.util.spec_from_file_location("reproduce07", path)
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    tiny = [ln for ln in ex.__doc__.splitlines() if "# tiny" in ln]
    scale = float(re.search(r"--scale (\S+)", tiny[0]).group(1))
    assert max(max(int(round(n * scale)), 2) for *_, n in ex.RUNS.values()) <= 3
    assert max(int(round(ex.BULK["n"] * min(1.0, 10 * scale))), 2) == 2


def _on_a_terminal(argv, cwd):
    """``python -m femnet argv`` with stderr on a pseudo-terminal: (rc, stdout, what stderr showed)."""
    import fcntl
    import pty
    import struct
    import subprocess
    import sys
    import termios
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))   # 120 columns
    try:
        p = subprocess.Popen([sys.executable, "-m", "femnet", *argv], cwd=cwd, stdout=subprocess.PIPE,
                             stderr=slave, text=True)
        os.close(slave)
        out = p.communicate(timeout=300)[0]
        err = b""
        while True:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                break
            if not chunk:
                break
            err += chunk
    finally:
        os.close(master)
    return p.returncode, out, err.decode(errors="replace")


@pytest.mark.parametrize("argv", [
    ["bulk", "--L-over-lc", "12", "--box", "2.5", "-n", "3", "--csv"],
    ["shear", "--L-over-lc", "8", "--box", "2.1", "-n", "2", "--strain-max", "0.1", "--steps", "2",
     "--log-from", "1e-3", "--csv"]])
def test_bulk_and_shear_csv_show_progress_on_a_terminal(tmp_path, argv):
    """A tqdm bar of networks on stderr when it is a terminal (before: silence until the table);
    stdout stays the table."""
    rc, out, err = _on_a_terminal(argv, tmp_path)
    assert rc == 0, err[-2000:]
    n = argv[argv.index("-n") + 1]
    assert f"{n}/{n}" in err and "net" in err, err[-2000:]
    assert out.splitlines()[0].startswith(("seed,", "strain,"))


# -- wording ---------------------------------------------------------------------------------------
def test_help_texts_say_what_the_commands_do(capsys):
    """``femnet --help`` names 3D (before: 2D only); ``bulk --box`` the 3D sides; ``modes`` the
    greens files it reads (before: ensemble files only)."""
    def help_of(*argv):
        assert main([*argv, "--help"]) == 0
        return " ".join(capsys.readouterr().out.split())
    assert "2D and 3D" in help_of()
    assert "Lx Ly Lz" in help_of("bulk") and "Lx Ly Lz" in help_of("shear")      # shear --dim 3 too
    text = help_of("modes")
    assert "femnet greens" in text and "--dim 3" in text


@pytest.fixture(scope="module")
def one_network_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("one")
    disc, g3 = str(d / "disc.h5"), str(d / "g3.h5")
    assert main(["ensemble", "--R", "0.5", "-n", "1", "--workers", "1", "-q", "-o", disc]) == 0
    run_greens(g3, 1, make_greens_params(**G3), workers=1, progress=False)
    return disc, g3


def test_modes_of_one_network_prints_no_nan_errors(one_network_files, capsys):
    """One network has no jackknife errors: said once, the ``± nan`` columns left blank
    (before: ``± nan`` in every cell), for a disc file and a 3D greens file."""
    for path in one_network_files:
        capsys.readouterr()
        assert main(["modes", path]) == 0
        out = capsys.readouterr().out
        assert "1 network: no standard errors" in out
        assert "±nan" not in out and "± nan" not in out and "+- nan" not in out, out[:2000]


def test_modes_json_tells_nan_from_infinite_and_names_failed_windows(tmp_path, capsys):
    """--json: NaN is null, an infinity the string "inf" (before: both null); a window of the
    decay-length systematics whose fit fails is listed in ``failed_windows`` and in the text
    (before: left out of xi_sys silently)."""
    import json

    from femnet.cli.modes import json_number
    assert [json_number(x) for x in (1.5, float("nan"), float("inf"), -float("inf"))] == [
        1.5, None, "inf", "-inf"]
    path = str(tmp_path / "e.h5")
    assert main(["ensemble", "--R", "0.5", "-n", "4", "--workers", "1", "-q", "-o", path]) == 0
    window = ["--r-min", "0.05", "--r-max", "0.45"]
    assert main(["modes", path, "--json", *window]) == 0
    d = json.loads(capsys.readouterr().out)["decay_lengths"]
    fitted = {k: v for k, v in d.items() if v["xi"] is not None and v["failed_windows"]}
    assert fitted, d                                    # a fit whose systematics miss a window
    name, v = next(iter(fitted.items()))
    assert all(w in v["windows"][1:] for w in v["failed_windows"])
    assert main(["modes", path, *window]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.strip().startswith(name + " "))
    a, b = v["failed_windows"][0]
    assert f"no fit over [{a:.3g}, {b:.3g}]" in line, line


# -- 3D command-line gaps ----------------------------------------------------------------------
def test_network_lattice_sets_its_joint_kind(tmp_path, capsys):
    """``femnet network --lattice --crosslinks welded`` (before: hinged only) is kept in the file,
    read back and carried into ``femnet problem --network``; a file without the key (written
    before) reads as hinged."""
    import json

    from femnet.io.npz import load_network
    w, h = str(tmp_path / "w.npz"), str(tmp_path / "h.npz")
    assert main(["network", "--dim", "3", "--lattice", "sc", "--cells", "3", "--crosslinks", "welded",
                 "-o", w]) == 0
    assert "welded joints" in capsys.readouterr().out
    net = load_network(w)
    assert net.crosslinks == "welded" and (net.joint == 1).all()
    assert main(["problem", "--network", w, "-o", str(tmp_path / "p.json")]) == 0
    assert json.loads((tmp_path / "p.json").read_text())["crosslinks"] == {"kind": "welded"}
    assert main(["network", "--dim", "3", "--lattice", "sc", "--cells", "3", "-o", h]) == 0
    with np.load(h) as z:
        old = {k: z[k] for k in z.files if k != "crosslinks"}
    np.savez(h, **old)
    assert load_network(h).crosslinks == "hinged" and (load_network(h).joint == 0).all()


def test_bulk_lattice_moduli_are_the_closed_forms(tmp_path, capsys):
    """``femnet bulk --dim 3 --lattice`` (before: no such option): the welded simple-cubic and
    the hinged FCC lattice give the closed-form tensors' isotropic G and K; options that do not
    apply to a lattice are refused."""
    from femnet.bulk.moduli import moduli
    from femnet.network.lattice3d import fcc_moduli, simple_cubic_moduli
    cases = [(["--lattice", "sc", "--cells", "3", "--crosslinks", "welded", "--l-b", "0.1"],
              moduli(simple_cubic_moduli(1.0, 1.0, 0.01, "welded"))),
             (["--lattice", "fcc", "--cells", "2"], moduli(fcc_moduli(1.0, 1.0)))]
    for argv, want in cases:
        assert main(["bulk", "--dim", "3", *argv, "-n", "1", "--csv"]) == 0
        head, row = capsys.readouterr().out.splitlines()[:2]
        got = dict(zip(head.split(","), row.split(",")))
        for k in ("G", "K"):
            assert float(got[k]) == pytest.approx(want[k], rel=5e-6), (argv, k)      # 6 digits printed
    for argv, words in [(["--lattice", "sc"], "--lattice needs --dim 3"),
                        (["--dim", "3", "--lattice", "sc", "--box", "3"], "--box applies to random"),
                        (["--dim", "3", "--lattice", "sc", "--L-over-lc", "6"], "--L-over-lc applies to"),
                        (["--dim", "3", "--cells", "3"], "--cells needs --lattice"),
                        (["--dim", "3", "--crosslinks", "welded"], "--crosslinks needs --lattice")]:
        assert words in one_line(capsys, ["bulk", *argv])


def test_floppy_hinged_problem_says_welded_crosslinks_make_it_rigid(tmp_path, capsys):
    """A fibre held by one hinged crosslink turns freely: the refusal says that welded or spring
    crosslinks make it rigid (before: only "support or crosslink them"; the README's hinged 3D
    rod table ends there); welded, the same problem solves."""
    from femnet.problem import Problem
    for joint, rc in (("hinged", 2), ("welded", 0)):
        prob = Problem.from_fibres([[0, 0], [1, 0], [2, 0], [1, -1], [1, 1]], [[0, 1, 2], [3, 1, 4]],
                                   kappa=1e-2, joint=joint)
        prob.fix[0] = True
        prob.force[4] = [1e-3, 0]
        path = tmp_path / f"{joint}.json"
        prob.write(path)
        argv = ["solve", str(path), "-o", str(tmp_path / f"{joint}.npz")]
        if rc:
            line = one_line(capsys, argv)
            assert "floppy" in line and "every crosslink is hinged" in line and \
                '"crosslinks": {"kind": "welded"}' in line, line
        else:
            assert main(argv) == 0


@pytest.mark.parametrize("length", [250, 255])
def test_long_legal_output_names_are_written(tmp_path, capsys, monkeypatch, length):
    """Output names up to the 255-byte limit (before: refused, "File name too long", for the
    temporary or lock file's longer name); a results file resumes under its lock."""
    net = "a" * (length - 4) + ".npz"
    g3 = "é" * ((length - 3) // 2) + "b" * ((length - 3) % 2) + ".h5"    # 2-byte characters too
    assert len(g3.encode()) == length
    monkeypatch.chdir(tmp_path)
    assert main(["network", "--R", "0.5", "-o", net]) == 0
    assert main([*G3_CLI, "-n", "1", "-o", g3]) == 0
    assert main([*G3_CLI, "-n", "2", "-o", g3]) == 0
    assert Store.load(g3).n_done == 2
    names = os.listdir(tmp_path)
    assert net in names and g3 in names and all(len(n.encode()) <= 255 for n in names)
    assert not [n for n in names if "tmp" in n]


# -- the hostile battery's classes -----------------------------------------------------------------
def _ctfire(path, Xa, vs):
    import scipy.io
    Fa = np.zeros((1, len(vs)), dtype=[("v", object)])
    for i, v in enumerate(vs):
        Fa[0, i]["v"] = np.asarray(v)
    scipy.io.savemat(path, {"data": {"Xa": Xa, "Fa": Fa}})
    return str(path)


BIG = str(2 ** 63 - 1)


@pytest.mark.parametrize("argv, words", [
    # degenerate CT-FIRE files: a column of numbers, four coordinates (before: "vertex number 2 is
    # not a whole number in 1..1", read as one vertex of six coordinates)
    (["problem", "--fibres", "{ct_column}"], "data.Xa must be (vertices, 2 or 3), got a vector of 6"),
    (["problem", "--fibres", "{ct_4}"], "data.Xa must be (vertices, 2 or 3), got (6, 4)"),
    # absurd lengths: a capture distance beyond every fibre (before: one crosslink per pair, then
    # "no fibre has two crosslinks"), lattice sizes and bending lengths (before: OverflowError)
    (["problem", "--fibres", "{cube}", "--capture", "1e300"], "--capture: 1e+300 is not shorter than the longest"),
    (["network", "--dim", "3", "--lattice", "fcc", "--L", "1e300"], "argument --L: expected a length"),
    (["bulk", "--dim", "3", "--lattice", "fcc", "--L", "1e300"], "argument --L: expected a length"),
    (["network", "--dim", "3", "--lattice", "fcc", "--l-b", "1e300"], "l_b = 1e+300 gives no finite"),
    # integers too large for the index types or the memory (before: OverflowError, or a run
    # without end)
    # (the memory guard refuses such a lattice first; the generator's own int64 check stays
    # for callers of femnet.network.simple_cubic)
    (["network", "--dim", "3", "--lattice", "sc", "--cells", BIG], "use fewer --cells"),
    (["bulk", "-n", BIG], "a smaller -n"),
    (["bulk", "--dim", "3", "--lattice", "sc", "--cells", "3", "-n", BIG], "a smaller -n"),
])
def test_hostile_inputs_refused_in_one_line(tmp_path, capsys, argv, words):
    src, out = tmp_path / "src", tmp_path / "out"
    src.mkdir()
    out.mkdir()
    X6 = np.array([[0, 0], [10, 10], [0, 10], [10, 0], [0, 5], [10, 5.]])
    files = {"ct_column": _ctfire(src / "ctFIREout_c.mat", X6[:, :1], [[1, 2]]),
             "ct_4": _ctfire(src / "ctFIREout_4.mat", np.ones((6, 4)), [[1, 2]]),
             "cube": str(src / "cube.csv")}
    (src / "cube.csv").write_text(CUBE + "1,0,0,0,1,1\n")
    argv = [a.format(**files) for a in argv]
    if argv[0] in ("problem", "network"):
        argv += ["-o", str(out / ("p.json" if argv[0] == "problem" else "n.npz"))]
    line = one_line(capsys, argv)
    assert words in line, line
    assert os.listdir(out) == []


def test_bench_says_how_long_it_runs(capsys):
    """``femnet bench --help`` says how long ``all`` takes and every benchmark its own time on
    stderr (before: no hint; ``all`` ran 25 minutes in silence between tables)."""
    assert main(["bench", "--help"]) == 0
    assert "all (25 minutes" in " ".join(capsys.readouterr().out.split())
    assert main(["bench", "pipeline", "-n", "1", "--R", "0.5"]) == 0
    assert capsys.readouterr().err.splitlines()[-1].startswith("# pipeline: ")


# -- the test suite --------------------------------------------------------------------------------
def test_readme_pytest_leaves_the_slow_tests_to_ci():
    """The README's ``pytest`` leaves out the tests marked slow (addopts), ``.ci/run`` runs them
    as well, and the README's development section gives the measured time of each."""
    import re
    toml = open(os.path.join(ROOT, "pyproject.toml")).read()
    assert "-m 'not slow'" in re.search(r'^addopts = "(.*)"$', toml, re.M).group(1)
    ci = open(os.path.join(ROOT, ".ci", "run")).read()
    assert re.search(r"^pytest && pytest -m slow$", ci, re.M)
    dev = README.split("## Development", 1)[1]
    assert "pytest -m slow" in dev and "2 cores" in dev and " min" in dev


def test_full_disk_shear_npz_leaves_no_partial_file(tmp_path):
    """``femnet shear -o s.npz`` (the npz form) under a 2 kB file limit: one line, and no
    truncated s.npz (before: a 2000-byte partial file was left)."""
    r = _limited([*SHEAR[:SHEAR.index("-q")], "-n", "1", "-o", "s.npz"], tmp_path, 2000)
    assert r.returncode == 2 and r.stderr.strip().splitlines()[-1] == \
        "femnet: error: cannot write s.npz: File too large", r.stderr[-2000:]
    assert os.listdir(tmp_path) == []


def test_full_disk_names_the_file_of_the_other_commands(tmp_path):
    """``femnet network`` under a 2 kB file limit: the one line names the file (before:
    ``femnet: error: File too large``)."""
    r = _limited(["network", "--R", "0.5", "-o", "n.npz"], tmp_path, 2000)
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        "femnet: error: n.npz: File too large"], r.stderr[-2000:]
    assert os.listdir(tmp_path) == []


def test_lattice_generator_refuses_more_bonds_than_its_indices():
    """The generator's own check (the command line's memory guard refuses such a lattice
    before): no integer overflow, one error."""
    from femnet.network import simple_cubic
    with pytest.raises(FemnetError, match="more bonds than int64"):
        simple_cubic(2 ** 62)


@pytest.mark.parametrize("argv,solver", [(["network", "--dim", "3", "-o", "n.npz"], False),
                                         (["solve", "p.json"], True)])
def test_out_of_memory_suggests_solver_only_where_the_command_has_it(capsys, monkeypatch,
                                                                     argv, solver):
    """A command without ``--solver`` (``network``) is not told to try it."""
    import femnet.cli as cli

    def oom(args):
        raise MemoryError

    monkeypatch.setattr(cli, "_quietly", lambda run, args: oom(args))
    line = one_line(capsys, argv)
    assert "out of memory" in line and ("--solver" in line) == solver


def test_shifted_solver_solves_definite_and_rounded_indefinite_matrices():
    """The diagnosis of a floppy problem factors its shifted matrix with CHOLMOD where it
    can (SuperLU took 14 s per factor on a hinged 3D rod table of 4e4 dofs) and falls back
    to SuperLU where a pivot is below zero: both solve the matrix they were given."""
    import scipy.sparse as sp
    from femnet.solvers.direct import shifted_solver
    rng = np.random.default_rng(4)
    n = 40
    B = rng.standard_normal((n, n))
    for shift in (1e-3, -1e-3):           # definite; one eigenvalue below zero
        A = B @ B.T / n
        w, V = np.linalg.eigh(A)
        w[0] = shift
        A = (V * w) @ V.T
        C = sp.coo_matrix(A)
        b = rng.standard_normal(n)
        x = shifted_solver(C.row, C.col, C.data, n)(b)
        assert np.linalg.norm(A @ x - b) < 1e-8 * np.linalg.norm(b) * np.linalg.norm(x), shift
