"""Hardening II, commands and numerics: every option acts or is refused, memory and
step guards, non-zero exit when everything failed, extreme numbers, scale-free
diagnosis of floppiness and conditioning, no numpy warnings.

Refusals are one line ``femnet: error: ...``, exit status 2, nothing written;
answers are checked against closed forms (a clamped cantilever of equal
segments with a tip force ``P`` deflects ``P L^3 / (3 kappa)`` for any number of
segments: Hermite beam elements are exact for it).
"""

import json
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

from femnet.cli import main
from femnet.problem import Problem, solve

TIP = "tip deflection"


def cantilever(path, n, P=1.0, L=1.0, mu=1.0, kappa=1.0):
    """A cantilever along +x of ``n`` equal segments, clamped at node 0, tip force P in +y."""
    d = {"femnet_problem": 1, "nodes": [[L * i / n, 0.0] for i in range(n + 1)],
         "fibres": [{"nodes": list(range(n + 1))}], "material": {"mu": mu, "kappa": kappa},
         "supports": [{"node": 0, "fix": ["x", "y", "theta"]}],
         "loads": [{"node": n, "force": [0.0, P]}]}
    path.write_text(json.dumps(d))
    return str(path)


def four_bar(path, kappa=1.0):
    """Three hinged bars on two pins: a mechanism."""
    d = {"femnet_problem": 1, "nodes": [[0, 0], [0, 1], [1, 1], [1, 0]],
         "fibres": [{"nodes": [0, 1]}, {"nodes": [1, 2]}, {"nodes": [2, 3]}],
         "material": {"mu": 1.0, "kappa": kappa},
         "supports": [{"node": 0, "fix": ["x", "y"]}, {"node": 3, "fix": ["x", "y"]}],
         "loads": [{"node": 1, "force": [1.0, 0.0]}]}
    path.write_text(json.dumps(d))
    return str(path)


def cross(path, k_theta, kind="spring"):
    """Two fibres crossing at node 1 (a spring / welded / hinged crosslink), pinned ends."""
    d = {"femnet_problem": 1, "nodes": [[0, 0], [1, 0], [2, 0], [1, -1], [1, 1]],
         "fibres": [{"nodes": [0, 1, 2]}, {"nodes": [3, 1, 4]}],
         "material": {"mu": 1.0, "kappa": 0.01}, "crosslinks": {"kind": kind, "k_theta": k_theta},
         "supports": [{"node": 0, "fix": ["x", "y"]}, {"node": 2, "fix": ["x", "y"]},
                      {"node": 3, "fix": ["x", "y"]}],
         "loads": [{"node": 4, "force": [1.0, 0.0]}]}
    path.write_text(json.dumps(d))
    return str(path)


def periodic(path, strain):
    """Two horizontal and two vertical welded fibres wrapping a 2 x 2 box, under ``strain``."""
    d = {"femnet_problem": 1, "nodes": [[0.5, 0.5], [1.5, 0.5], [0.5, 1.5], [1.5, 1.5]],
         "fibres": [{"nodes": [0, 1, 0], "shifts": [[0, 0], [1, 0]]},
                    {"nodes": [2, 3, 2], "shifts": [[0, 0], [1, 0]]},
                    {"nodes": [0, 2, 0], "shifts": [[0, 0], [0, 1]]},
                    {"nodes": [1, 3, 1], "shifts": [[0, 0], [0, 1]]}],
         "material": {"mu": 1.0, "kappa": 0.01}, "crosslinks": {"kind": "welded"},
         "box": [2, 2], "strain": strain}
    path.write_text(json.dumps(d))
    return str(path)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("h2")
    net = str(d / "net.npz")
    assert main(["network", "--R", "0.5", "--seed", "2", "-o", net]) == 0
    sol = str(d / "sol.npz")
    assert main(["solve", net, "-o", sol]) == 0
    h5 = str(d / "run.h5")
    assert main(["ensemble", "--R", "0.4", "-n", "2", "--workers", "1", "--radial-bins", "4",
                 "--angular-bins", "8", "--cart-bins", "4", "--batches", "2", "-q", "-o", h5]) == 0
    return dict(dir=d, net=net, sol=sol, h5=h5, cant=cantilever(d / "c10.json", 10),
                per=periodic(d / "per.json", [[0.01, 0], [0, 0]]))


def refused(capsys, argv, out_dir, *words):
    """``femnet argv``: exit status 2, one error line containing ``words``, no
    warnings, nothing new in ``out_dir`` (None: not checked)."""
    before = set(os.listdir(out_dir)) if out_dir else None
    capsys.readouterr()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rc = main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, (argv, rc, err)
    assert len(lines) == 1 and lines[0].startswith("femnet: error: "), (argv, err)
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert not caught, [str(w.message) for w in caught]
    assert out_dir is None or set(os.listdir(out_dir)) == before, argv
    return lines[0]


# -- 1. every option acts or is refused --------------------------------------------------
def test_problem_network_overrides_act_and_are_stated(files, tmp_path, capsys):
    from femnet.frame.dofs import SPRING, WELDED
    from femnet.problem.model import crosslink_nodes
    out = str(tmp_path / "p.json")
    assert main(["problem", "--network", files["net"], "--crosslinks", "welded", "--mu", "3",
                 "--kappa", "2e-5", "-o", out]) == 0
    assert "note: the network's own values replaced by crosslinks = welded, mu = 3, kappa = 2e-05" \
        in capsys.readouterr().out
    p = Problem.read(out)
    xl = crosslink_nodes(p)
    assert np.all(p.joint[xl] == WELDED) and np.all(p.fibre_mu == 3) and np.all(p.fibre_kappa == 2e-5)
    assert p.metadata["overrides"] == {"crosslinks": "welded", "mu": 3.0, "kappa": 2e-5}
    assert main(["problem", "--network", files["net"], "--crosslinks", "spring", "--k-theta", "0.5",
                 "-o", out]) == 0
    p = Problem.read(out)
    assert np.all(p.joint[xl] == SPRING) and np.all(p.k_theta[xl] == 0.5)
    # without options: the network's own values, no note
    capsys.readouterr()
    assert main(["problem", "--network", files["net"], "-o", out]) == 0
    assert "note" not in capsys.readouterr().out and "overrides" not in Problem.read(out).metadata


OPTION_REFUSALS = [
    (["problem", "--network", "{net}", "--k-theta", "2", "-o", "{out}/p.json"], ["--k-theta", "spring"]),
    (["problem", "--network", "{net}", "--crosslinks", "spring", "-o", "{out}/p.json"], ["--k-theta"]),
    (["solve", "{cant}", "--steps", "5", "-o", "{out}/s.npz"], ["--steps", "needs --nonlinear"]),
    (["solve", "{cant}", "--arc-length", "-o", "{out}/s.npz"], ["--arc-length needs --nonlinear"]),
    (["solve", "{cant}", "--load", "dipole", "-o", "{out}/s.npz"], ["--load", "networks"]),
    (["solve", "{cant}", "--delta", "2", "-o", "{out}/s.npz"], ["--delta", "networks"]),
    (["solve", "{cant}", "--angle", "30", "-o", "{out}/s.npz"], ["--angle", "networks"]),
    (["solve", "{cant}", "--f", "2", "-o", "{out}/s.npz"], ["--f", "networks"]),
    (["solve", "{cant}", "--midpoints", "-o", "{out}/s.npz"], ["--midpoints", "networks"]),
    (["solve", "{net}", "--min-segment", "0.1", "-o", "{out}/s.npz"], ["--min-segment", "problem files"]),
    (["solve", "{net}", "--load", "dipole", "--angle", "3", "-o", "{out}/s.npz"], ["--angle", "monopole"]),
    (["solve", "{net}", "--load", "dipole", "--f", "3", "-o", "{out}/s.npz"], ["--f", "monopole"]),
    (["solve", "{net}", "--delta", "2", "-o", "{out}/s.npz"], ["--delta", "dipole"]),
    (["solve", "{net}", "--solver", "amg", "--ordering", "nd", "-o", "{out}/s.npz"], ["--ordering"]),
    (["modes", "{h5}", "--csv", "--r-min", "0.1"], ["--r-min", "--json"]),
    (["bench", "scaling", "--R", "2"], ["--R", "pipeline"]),
    (["bench", "pipeline", "--radii", "1"], ["--radii", "scaling"]),
    (["bench", "scaling", "-n", "2"], ["-n"]),
    (["ensemble", "--R", "0.4", "-n", "1", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1",
      "-o", "{out}/r.h5"], ["--workers", "--scheduler"]),
    (["greens", "--box", "2.5", "-n", "1", "--sources", "1", "--workers", "2", "--scheduler",
      "tcp://127.0.0.1:1", "-o", "{out}/g.h5"], ["--workers", "--scheduler"]),
]


# hostile values found beyond the list
OPTION_REFUSALS += [
    (["problem", "--network", "{net}", "--kappa", "1e-320", "-o", "{out}/p.json"],
     ["p.json not written", "fibres[0].kappa", "double precision"]),
    (["greens", "--box", "3", "-n", "1", "--sources", str(10 ** 23), "-o", "{out}/g.h5"],
     ["--sources", "below 2^63"]),
    (["ensemble", "-n", str(10 ** 26), "-o", "{out}/r.h5"], ["--networks", "below 2^63"]),
    (["solve", "{net}", "--angle", "1e308", "-o", "{out}/s.npz"], ["--angle", "resolve a degree"]),
    (["solve", "{cant}", "--solver", "cholmod:tol=1e-300", "-o", "{out}/s.npz"], ["tol", "1e-15"]),
    (["shear", "--strain-max", "1e300", "-n", "1"], ["--strain-max", "1e+150"]),
    (["shear", "--log-from", "1e-320", "-n", "1"], ["--log-from", "1e-150"]),
    (["modes", "{h5}", "--r-min", "1e308"], ["--r-min", "no radial bin"]),
    (["modes", "{h5}", "--json", "--r-max", "1e-300"], ["--r-max", "no radial bin"]),
    (["solve", "{net}", "--f", "1e308", "-o", "{out}/s.npz"], ["overflows double precision"]),
    (["solve", "{net}", "--load", "dipole", "--delta", "1e308", "-o", "{out}/s.npz"],
     ["overflows double precision"]),
]


@pytest.mark.parametrize("argv,words", OPTION_REFUSALS, ids=[" ".join(a[:1] + a[2:4]) for a, _ in
                                                               OPTION_REFUSALS])
def test_option_that_does_not_act_is_refused(files, tmp_path, capsys, argv, words):
    argv = [a.format(out=tmp_path, **files) for a in argv]
    refused(capsys, argv, tmp_path, *words)


def test_options_that_act_still_run(files, tmp_path, capsys):
    assert main(["solve", files["net"], "--load", "dipole", "--delta", "0.5",
                 "-o", str(tmp_path / "d.npz")]) == 0
    assert main(["solve", files["cant"], "--nonlinear", "--steps", "2",
                 "-o", str(tmp_path / "n.npz")]) == 0


# -- 2. memory and step guards -------------------------------------------------------------
@pytest.mark.parametrize("argv,words", [
    (["shear", "--box", "60", "-n", "1"], ["needs about", "GB", "--box"]),
    (["shear", "--box", "1e9", "-n", "1"], ["needs about", "--box"]),
    (["greens", "--box", "60", "-n", "1", "--sources", "1", "-o", "{out}/g.h5"],
     ["needs about", "--box"]),
    (["shear", "--steps", "100000000", "-n", "1"], ["--steps", "at most 1000000", "GB"]),
    (["solve", "{cant}", "--nonlinear", "--steps", "100000000", "-o", "{out}/s.npz"],
     ["--steps", "at most 1000000", "GB"]),
])
def test_guards_refuse_up_front(files, tmp_path, capsys, monkeypatch, argv, words):
    import femnet.guard
    monkeypatch.setattr(femnet.guard, "available_bytes", lambda: 16e9)   # any machine alike
    argv = [a.format(out=tmp_path, **files) for a in argv]
    refused(capsys, argv, tmp_path, *words)


# -- 3. total failure is an error, with the first real reason ---------------------------
def test_greens_without_enough_crosslinks_fails_with_the_reason(tmp_path, capsys):
    """The exit status and the one line say that no network could supply the sources, and
    why; the new file, without one usable network, is not left (far more sources than a
    network can have: refused up front, tests/test_hardening3.py)."""
    out = str(tmp_path / "g.h5")
    line = refused(capsys, ["greens", "--L-over-lc", "15", "--box", "2.5", "-n", "2", "--sources",
                            "1500", "--workers", "1", "-q", "-o", out], tmp_path,
                   "no network of 2", "generation: 2", "fewer than the 1500 sources")
    assert "network 0" in line


def test_shear_without_any_curve_fails_with_the_reason(tmp_path, capsys):
    refused(capsys, ["shear", "--L-over-lc", "4", "--box", "2.5", "-n", "2", "-o",
                     str(tmp_path / "s.npz")], tmp_path, "no network of 2 has a shear curve",
            "no-spanning-cluster: 2", "no cluster wraps")


# -- 4. extreme numbers: an error or a correct result -----------------------------------------
def test_periodic_strain_1e300_is_refused_not_ok_with_inf(tmp_path, capsys):
    path = periodic(tmp_path / "p.json", [[1e300, 0], [0, 0]])
    refused(capsys, ["solve", path, "-o", str(tmp_path / "s.npz")], tmp_path,
            "beyond the range of double precision", "energy about 1e600")


def test_periodic_strain_answer_is_linear_in_the_strain(tmp_path):
    """The same problem at strain 1e-3 and 1e-103: answers in proportion (solved in
    its own units, not underflowed); at 1e-203 the energy (1e-405) is beyond double
    precision: refused."""
    a = solve(Problem.read(periodic(tmp_path / "a.json", [[1e-3, 2e-4], [0, -1e-3]])))
    b = solve(Problem.read(periodic(tmp_path / "b.json", [[1e-103, 2e-104], [0, -1e-103]])))
    np.testing.assert_allclose(b.displacement, a.displacement * 1e-100, rtol=1e-9,
                               atol=1e-12 * 1e-100 * np.abs(a.displacement).max())
    np.testing.assert_allclose(b.axial_force, a.axial_force * 1e-100, rtol=1e-9,
                               atol=1e-12 * 1e-100 * np.abs(a.axial_force).max())
    assert b.energy == pytest.approx(a.energy * 1e-200, rel=1e-9)
    from femnet.errors import FemnetError
    with pytest.raises(FemnetError, match="energy about 1e-405"):
        solve(Problem.read(periodic(tmp_path / "c.json", [[1e-203, 2e-204], [0, -1e-203]])))


def test_greens_box_is_in_units_of_L(tmp_path, capsys):
    """--L 1e-100 is the same run as --L 1 (lengths scaled): the same networks
    succeed, the same bins, finite results."""
    from femnet.ensemble import Store
    base = ["greens", "--L-over-lc", "15", "--box", "2.5", "-n", "2", "--sources", "2",
            "--workers", "1", "-q", "--angular-bins", "8", "--batches", "2"]
    a, b = str(tmp_path / "a.h5"), str(tmp_path / "b.h5")
    assert main(base + ["-o", a]) == 0
    assert main(base + ["--L", "1e-100", "-o", b]) == 0
    sa, sb = Store.load(a), Store.load(b)
    assert sb.n_ok == sa.n_ok == 2 and sb.polar.shape == sa.polar.shape
    assert np.all(np.isfinite(sb.polar)) and np.all(np.isfinite(sb.scalars))


def test_view_extremes(files, tmp_path, capsys):
    pytest.importorskip("pyvista")
    refused(capsys, ["view", files["sol"], "--scale", "1e308", "--screenshot",
                     str(tmp_path / "v.png")], tmp_path, "--scale", "single-precision")
    for name in ("noext", "v.PNG", "v.tmp"):
        refused(capsys, ["view", files["sol"], "--screenshot", str(tmp_path / name)], tmp_path,
                "--screenshot", "expected a picture file name")


# -- 5. diagnosis relative to the problem's own scales ----------------------------------------
def test_long_cantilever_solves_to_the_closed_form(tmp_path):
    sol = solve(Problem.read(cantilever(tmp_path / "c.json", 1000, P=1.0)))
    assert sol.displacement[-1, 1] == pytest.approx(1.0 / 3.0, rel=1e-9)


@pytest.mark.parametrize("n", [5000, 20000])
def test_very_long_cantilever_is_ill_conditioned_not_floppy(tmp_path, capsys, n):
    line = refused(capsys, ["solve", cantilever(tmp_path / "c.json", n), "-o",
                            str(tmp_path / "s.npz")], tmp_path, "ill-conditioned",
                   "not a mechanism")
    assert "floppy" not in line


def test_mechanisms_are_still_floppy(tmp_path, capsys):
    for kappa in ("1", "1e-6", "1e-12"):
        refused(capsys, ["solve", four_bar(tmp_path / "m.json", float(kappa)), "-o",
                         str(tmp_path / "s.npz")], tmp_path, "floppy", "mechanism")


def test_stiff_spring_crosslinks(tmp_path, capsys):
    """k_theta -> inf is the welded crosslink: 1e10 kappa/l solves to the welded answer;
    beyond 1e12 (and 1e308) it is refused as numerically welded, never a mechanism."""
    welded = solve(Problem.read(cross(tmp_path / "w.json", 0.0, "welded")))
    stiff = solve(Problem.read(cross(tmp_path / "s.json", 1e8)))     # 1e10 kappa / l
    np.testing.assert_allclose(stiff.displacement, welded.displacement, rtol=1e-8, atol=1e-12)
    for k in ("1e13", "1e308"):
        line = refused(capsys, ["solve", cross(tmp_path / "x.json", float(k)), "-o",
                                str(tmp_path / "x.npz")], tmp_path, "k_theta", "numerically welded",
                       "node 1")
        assert "mechanism" not in line and "floppy" not in line


@pytest.mark.parametrize("kw,words", [
    (dict(P=1e308), ["beyond the range of double precision", "1e615"]),
    (dict(P=1e-308), ["beyond the range of double precision"]),    # the energy underflows
    (dict(kappa=5e-324), ["fibres[0].kappa"]),
    (dict(L=1e-300), ["fibres[0].kappa"]),                         # l_b / l = 1e302
])
def test_extreme_magnitudes_one_line_no_warning(tmp_path, capsys, kw, words):
    refused(capsys, ["solve", cantilever(tmp_path / "c.json", 100, **kw), "-o",
                     str(tmp_path / "s.npz")], tmp_path, *words)


@pytest.mark.parametrize("s,t,f", [(1e150, 1e-100, 1e-150), (1e-100, 1e200, 1e100), (1e-5, 1.0, 1.0),
                                   (1.0, 1e-300, 1e-300), (1e100, 1e100, 1e-100)])
def test_uniformly_scaled_cantilever_scales_its_answer(tmp_path, s, t, f):
    """Lengths x s, moduli x t (kappa x t s^2), force x f: tip deflection x f s / t."""
    sol = solve(Problem.read(cantilever(tmp_path / "c.json", 100, P=f, L=s, mu=t,
                                        kappa=t * s * s)))
    assert sol.displacement[-1, 1] == pytest.approx(f * s / t / 3.0, rel=1e-9)
    assert sol.reaction_moment[0] == pytest.approx(-f * s, rel=1e-9)
    assert sol.energy == pytest.approx(0.5 * f * f * s / t / 3.0, rel=1e-9)


def test_no_numpy_warning_reaches_a_real_process(tmp_path):
    path = cantilever(tmp_path / "c.json", 100, P=1e308)
    p = subprocess.run([sys.executable, "-m", "femnet", "solve", path, "-o", str(tmp_path / "s.npz")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "Warning" not in p.stderr and not (tmp_path / "s.npz").exists()


def test_nan_residual_fails_the_certificate():
    """A right-hand side whose work overflows: NaN residuals are not 'below tol'."""
    import scipy.sparse as sp

    from femnet.errors import FemnetError
    from femnet.solvers import make_solver
    K = sp.diags([2.0, 2.0, 2.0]) - sp.diags([1.0, 1.0], 1) - sp.diags([1.0, 1.0], -1)
    with np.errstate(all="ignore"), pytest.raises(FemnetError):
        make_solver(sp.csr_matrix(K), ("cholmod", {})).solve(np.array([1e308, -1e308, 1e308]))
