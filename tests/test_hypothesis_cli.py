"""Property-based tests: random bad arguments and corrupted files never end in a traceback.

Every numeric argument of every command gets random invalid values (text
that is no number, nan/inf, out-of-range numbers, sizes that cannot fit in
memory); the command must exit with status 2 and print exactly one line
``femnet: error: ...``, before writing anything.  A problem scaled uniformly
by random factors (lengths x s, moduli x t, loads x f) gets the same verdict
as the unscaled one and, where it solves, the answer scaled by f s / t.  Random corruptions of a
network npz and of an ensemble results file must either load (they may still
be valid) or be refused with a :class:`FemnetError`, never with another
exception.  Commands run in-process through :func:`femnet.cli.main`.
"""

import contextlib
import io
import os
import re

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

from femnet.cli import main  # noqa: E402
from femnet.errors import FemnetError  # noqa: E402

# derandomize: CI explores the same examples every run (a red CI must be reproducible);
# run with HYPOTHESIS_RANDOM=1 to search new ones
SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow],
                derandomize=not os.environ.get("HYPOTHESIS_RANDOM"))


def _is_float(s):
    try:
        float(s)
        return True
    except ValueError:
        return False


def _is_int(s):
    s = s.strip()
    return s.isascii() and s.lstrip("-").isdigit()


text = st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=8)
not_a_number = text.filter(lambda s: not _is_float(s))
not_finite = st.sampled_from(["nan", "inf", "-inf", "NaN", "Infinity", "1e999", "-1e400"])
numbers = st.floats(allow_nan=False, allow_infinity=False)
BAD = {
    "positive": st.one_of(not_a_number, not_finite, numbers.map(lambda x: repr(-abs(x)))),
    "finite": st.one_of(not_a_number, not_finite),
    "nonnegative": st.one_of(not_a_number, not_finite,
                             numbers.map(lambda x: repr(-abs(x) - 1e-300))),
    "nonzero": st.one_of(not_a_number, not_finite, st.sampled_from(["0", "-0.0", "0e5"])),
    "positive_int": st.one_of(text.filter(lambda s: not _is_int(s)),
                              st.integers(max_value=0).map(str),
                              numbers.map(lambda x: repr(x) if "." in repr(x) else repr(x) + ".5")),
    "nonnegative_int": st.one_of(text.filter(lambda s: not _is_int(s)),
                                 st.integers(max_value=-1).map(str)),
    "seed": st.one_of(text.filter(lambda s: not _is_int(s)), st.integers(max_value=-1).map(str),
                      st.integers(min_value=2 ** 63).map(str), st.just("1.0")),
    # sizes no machine here holds: the memory guard must refuse them before any work
    "huge_R": st.floats(min_value=300, max_value=1e300).map(repr),
    "huge_density": st.floats(min_value=1e5, max_value=1e300).map(repr),
    "huge_box": st.floats(min_value=1e3, max_value=1e300).map(repr),
    "huge_rings": st.integers(min_value=10 ** 5, max_value=10 ** 30).map(str),
}

NETWORK_ARGS = [("--R", "positive"), ("--L", "positive"), ("--lambda-over-L", "positive"),
                ("--l-b", "positive"), ("--L-over-lc", "finite"), ("--min-segment", "nonnegative"),
                ("--R", "huge_R"), ("--L-over-lc", "huge_density")]
ARGS = {
    "network": NETWORK_ARGS + [("--seed", "seed")],
    "solve": [("--angle", "finite"), ("--f", "nonzero"), ("--delta", "nonzero")],
    "ensemble": NETWORK_ARGS + [
        ("--networks", "nonnegative_int"), ("--seed", "seed"), ("--workers", "positive_int"),
        ("--radial-bins", "positive_int"), ("--angular-bins", "positive_int"),
        ("--cart-bins", "positive_int"), ("--batches", "positive_int"),
        ("--block", "positive_int"), ("--flush-interval", "nonnegative")],
    "modes": [("--r-min", "nonnegative"), ("--r-max", "nonnegative")],
    "continuum": [("--nu", "finite"), ("--mu", "positive"), ("--R", "positive"),
                  ("--nr", "positive_int"), ("--rings", "positive_int"),
                  ("--rings", "huge_rings")],
    "bulk": [a for a in NETWORK_ARGS if a[0] != "--R"] + [
        ("--box", "positive"), ("--box", "huge_box"), ("-n", "positive_int"),
        ("--seed", "seed")],
    "bench": [("--R", "positive"), ("--R", "huge_R"), ("-n", "positive_int")],
    "demo": [("--seed", "seed")],
    "view": [("--scale", "nonnegative")],
    "shear": [("--box", "positive"), ("--box", "huge_box"), ("--strain-max", "positive"),
              ("--steps", "positive_int"), ("-n", "positive_int"), ("--log-from", "positive")],
    "greens": [("--box", "positive"), ("--box", "huge_box"), ("--sources", "positive_int"),
               ("--networks", "positive_int"), ("--L", "positive")],
}
CASES = [(cmd, opt, kind) for cmd, args in ARGS.items() for opt, kind in args]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("hyp")
    net, sol, h5 = str(d / "net.npz"), str(d / "sol.npz"), str(d / "run.h5")
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert main(["network", "--R", "0.5", "--seed", "4", "-o", net]) == 0
        assert main(["solve", net, "-o", sol]) == 0
        assert main(["ensemble", "--R", "0.4", "-n", "3", "--workers", "1", "-q",
                     "--radial-bins", "4", "--angular-bins", "8", "--cart-bins", "4",
                     "--batches", "2", "-o", h5]) == 0
    out = d / "out"
    out.mkdir()
    return dict(dir=d, net=net, sol=sol, h5=h5, out=out)


def base_argv(cmd, f):
    out = str(f["out"])
    return {"network": ["network", "-o", f"{out}/n.npz"],
            "solve": ["solve", f["net"], "-o", f"{out}/s.npz"],
            "ensemble": ["ensemble", "-n", "2", "--workers", "1", "-q", "-o", f"{out}/r.h5"],
            "modes": ["modes", f["h5"]],
            "continuum": ["continuum"],
            "bulk": ["bulk", "-n", "1", "-o", f"{out}/b.csv"],
            "bench": ["bench", "pipeline"],
            "demo": ["demo", "-o", f"{out}/d.png"],
            "view": ["view", f["sol"], "--screenshot", f"{out}/v.png"],
            "shear": ["shear", "-n", "1", "-o", f"{out}/sh.npz"],
            "greens": ["greens", "--box", "3", "-n", "1", "--sources", "1", "--workers", "1", "-q",
                       "-o", f"{out}/g.h5"]}[cmd]


def run(argv):
    """``(status, stdout, stderr)`` of ``femnet argv`` run in this process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


def assert_one_line_error(rc, err, argv):
    lines = err.strip().splitlines()
    assert rc == 2, (argv, rc, err)
    assert len(lines) == 1 and re.match(r"femnet: error: \S", lines[0]), (argv, err)


@pytest.mark.parametrize("cmd,opt,kind", CASES, ids=[f"{c} {o} {k}" for c, o, k in CASES])
@settings(max_examples=25, **SETTINGS)
@given(data=st.data())
def test_bad_numbers_one_line_no_output(files, cmd, opt, kind, data):
    from femnet.guard import available_bytes
    if kind.startswith("huge") and available_bytes() is None:
        pytest.skip("no /proc/meminfo: the memory guard cannot know the available memory")
    value = data.draw(BAD[kind], label=f"{opt} value")
    argv = base_argv(cmd, files) + [f"{opt}={value}"]
    rc, _, err = run(argv)
    assert_one_line_error(rc, err, argv)
    if kind.startswith("huge"):   # counts of 2^63 and more are refused by their type
        assert "needs about" in err or "below 2^63" in err, err
    else:
        assert opt in err or (opt == "--networks" and "-n" in err), err
    assert os.listdir(files["out"]) == []


# -- corrupted npz files ------------------------------------------------------------------
DTYPES = st.sampled_from([np.float64, np.float32, np.int64, np.int8, np.uint16, np.bool_,
                          np.complex128, np.dtype("<U3")])
ANY_ARRAY = DTYPES.flatmap(lambda dt: hnp.arrays(dt, hnp.array_shapes(min_dims=0, max_dims=3,
                                                                       max_side=6)))


def _keys(path):
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


@st.composite
def corrupted_npz(draw, good):
    d = dict(good)
    kind = draw(st.sampled_from(["replace", "delete", "scale", "bytes"]))
    key = draw(st.sampled_from(sorted(d)))
    if kind == "replace":
        d[key] = draw(ANY_ARRAY)
    elif kind == "delete":
        d.pop(key)
    elif kind == "scale":   # right dtype, wrong values: negative, nan, huge, out of range
        factor = draw(st.sampled_from([-1, 0, 10 ** 6, np.nan, np.inf]))
        a = d[key]
        if a.dtype.kind == "f":
            d[key] = a * factor
        elif a.dtype.kind in "iu" and np.isfinite(factor):
            d[key] = a.astype(np.int64) * int(factor)
    return kind, d, draw(st.integers(0, 10 ** 6)), draw(st.binary(min_size=1, max_size=16))


def _corrupt_copy(data, files, which, name):
    """Draw a corruption of ``files[which]`` and write it to ``files["dir"] / name``; its path."""
    src = files[which]
    kind, d, pos, junk = data.draw(corrupted_npz(_keys(src)))
    path = str(files["dir"] / name)
    if kind == "bytes":
        raw = bytearray(open(src, "rb").read())
        pos %= len(raw)
        raw[pos:pos + len(junk)] = junk
        if pos % 2:
            raw = raw[:pos]          # and truncated
        open(path, "wb").write(bytes(raw))
    else:
        np.savez(path, **d)
    return path


@settings(max_examples=50, **SETTINGS)
@given(data=st.data())
def test_corrupted_network_npz_loads_or_refuses(files, data):
    from femnet.io.npz import load_network
    from femnet.network.model import Network
    path = _corrupt_copy(data, files, "net", "corrupt.npz")
    try:
        assert isinstance(load_network(path), Network)
    except FemnetError as exc:
        assert "\n" not in str(exc) and str(exc)


@settings(max_examples=25, **SETTINGS)
@given(data=st.data())
def test_corrupted_solution_through_the_cli(files, data):
    """``femnet view`` of a corrupted solution: a picture or one error line."""
    path = _corrupt_copy(data, files, "sol", "corrupt_sol.npz")
    _view_or_one_line_error(path, files["dir"] / "shot.png")


def _view_or_one_line_error(path, shot):
    """``femnet view path --screenshot shot`` writes the picture, or fails with one
    error line and no picture."""
    argv = ["view", str(path), "--screenshot", str(shot)]
    rc, _, err = run(argv)
    if rc != 0:
        assert_one_line_error(rc, err, argv)
        assert not shot.exists()
    else:
        shot.unlink()


# -- corrupted results files ----------------------------------------------------------------
ATTR_VALUES = st.one_of(st.integers(-10 ** 12, 10 ** 12), numbers, st.just(np.nan), text,
                        hnp.arrays(np.float64, st.integers(0, 4)))


@st.composite
def h5_edit(draw, names, attrs):
    kind = draw(st.sampled_from(["attr", "del_attr", "dataset", "del_dataset", "bytes"]))
    if kind in ("attr", "del_attr"):
        return kind, draw(st.sampled_from(attrs)), draw(ATTR_VALUES)
    if kind in ("dataset", "del_dataset"):
        return kind, draw(st.sampled_from(names)), draw(ANY_ARRAY.filter(
            lambda a: a.dtype.kind != "U"))
    return kind, draw(st.integers(0, 10 ** 6)), draw(st.binary(min_size=1, max_size=64))


@settings(max_examples=40, **SETTINGS)
@given(data=st.data())
def test_corrupted_results_file_loads_or_refuses(files, data):
    import shutil

    import h5py

    from femnet.ensemble.store import Store
    with h5py.File(files["h5"], "r") as f:
        names, attrs = sorted(f), sorted(f.attrs)
    kind, what, value = data.draw(h5_edit(names, attrs))
    path = str(files["dir"] / "corrupt.h5")
    shutil.copy(files["h5"], path)
    if kind == "bytes":
        raw = bytearray(open(path, "rb").read())
        what %= len(raw)
        raw[what:what + len(value)] = value
        open(path, "wb").write(bytes(raw))
    else:
        with h5py.File(path, "r+") as f:
            if kind == "attr":
                f.attrs[what] = value
            elif kind == "del_attr":
                del f.attrs[what]
            else:
                del f[what]
                if kind == "dataset":
                    f[what] = value
            if "checksum" in f.attrs and data.draw(st.booleans()):   # as a file from before the checksum
                del f.attrs["checksum"]
    try:
        assert Store.load(path).n_done >= 0
    except FemnetError as exc:
        assert "\n" not in str(exc) and str(exc)
    argv = ["modes", path, "--csv"]
    rc, _, err = run(argv)
    if rc != 0:
        assert_one_line_error(rc, err, argv)


@pytest.fixture(scope="module")
def vtu(files):
    pytest.importorskip("pyvista")
    path = str(files["dir"] / "sol.vtu")
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["solve", files["net"], "-o", str(files["dir"] / "s2.npz"),
                     "--vtu", path]) == 0
    return path


@settings(max_examples=25, **SETTINGS)
@given(pos=st.integers(0, 10 ** 6), junk=st.binary(min_size=1, max_size=32),
       cut=st.booleans())
def test_corrupted_vtu_through_the_cli(files, vtu, pos, junk, cut):
    """``femnet view`` of a VTU with bytes overwritten (and maybe truncated)."""
    raw = bytearray(open(vtu, "rb").read())
    pos %= len(raw)
    raw[pos:pos + len(junk)] = junk
    path = files["dir"] / "corrupt.vtu"
    path.write_bytes(bytes(raw[:pos + len(junk)] if cut else raw))
    _view_or_one_line_error(path, files["dir"] / "shot_vtu.png")


# -- scale invariance of the diagnosis ---------------------------------------------------------
def _frames():
    """Small problems with a known verdict: a cantilever and a welded crossing (solve),
    a hinged three-bar linkage (floppy), a crossing with a spring 1e15 times the fibres'
    bending stiffness (refused as numerically welded)."""
    from femnet.problem import Problem
    cant = Problem.from_fibres([[i / 8, 0.0] for i in range(9)], [list(range(9))], mu=1.0,
                               kappa=1e-3)
    cant.fix[0] = True
    cant.force[8] = [0.3, 1.0]
    four = Problem.from_fibres([[0, 0], [0, 1], [1, 1], [1, 0]], [[0, 1], [1, 2], [2, 3]])
    four.fix[[0, 3], :2] = True
    four.force[1] = [1.0, 0.0]
    out = {"cantilever": cant, "linkage": four}
    for name, joint, k in (("welded", "welded", 0.0), ("stiff spring", "spring", 1e13)):
        p = Problem.from_fibres([[0, 0], [1, 0], [2, 0], [1, -1], [1, 1]], [[0, 1, 2], [3, 1, 4]],
                                kappa=0.01, joint=joint, k_theta=k)
        p.fix[[0, 2, 3], :2] = True
        p.force[4] = [1.0, 0.5]
        p.moment_node, p.moment_fibre, p.moment_value = np.array([1]), np.array([0]), np.array([0.2])
        out[name] = p
    return out


def _scaled(p, s, t, f):
    from dataclasses import replace
    return replace(p, points=p.points * s, fibre_mu=p.fibre_mu * t, fibre_kappa=p.fibre_kappa * t * s * s,
                   k_theta=p.k_theta * t * s, force=p.force * f, moment_value=p.moment_value * f * s)


def _verdict(p):
    from femnet.problem import solve
    try:
        return "ok", solve(p)
    except FemnetError as exc:
        return type(exc).__name__ + (": welded" if "numerically welded" in str(exc) else ""), None


FRAMES = _frames()
BASE_VERDICTS = {k: _verdict(p) for k, p in FRAMES.items()}
EXPONENT = st.integers(-120, 120)


@pytest.mark.parametrize("name", list(FRAMES))
@settings(max_examples=30, **SETTINGS)
@given(a=EXPONENT, b=EXPONENT, c=EXPONENT, ms=st.floats(1, 10), mt=st.floats(1, 10),
       mf=st.floats(1, 10))
def test_uniform_scaling_keeps_the_verdict_and_scales_the_answer(name, a, b, c, ms, mt, mf):
    from hypothesis import assume
    s, t, f = ms * 10.0 ** a, mt * 10.0 ** b, mf * 10.0 ** c
    # the scaled problem's own numbers and its answer stay within double range
    assume(abs(b + 2 * a) < 290 and abs(c + a - b) < 280 and abs(2 * c + a - b) < 280)
    verdict, sol = _verdict(_scaled(FRAMES[name], s, t, f))
    base, ref = BASE_VERDICTS[name]
    assert verdict == base, (name, s, t, f)
    if sol is not None:
        u = f * s / t
        np.testing.assert_allclose(sol.displacement / u, ref.displacement, rtol=1e-8,
                                   atol=1e-9 * np.abs(ref.displacement).max())
        np.testing.assert_allclose(sol.axial_force / f, ref.axial_force, rtol=1e-7,
                                   atol=1e-9 * np.abs(ref.axial_force).max())
        assert sol.energy / (f * u) == pytest.approx(ref.energy, rel=1e-8)
