"""Large simple shear of periodic networks: linear limit, virial, work, stiffening, CLI."""

import subprocess
import sys

import numpy as np
import pytest

from femnet.bulk.ensemble import BULK_MIN_SEGMENT
from femnet.bulk.tensor import elastic_tensor
from femnet.network.periodic import make_periodic_network
from femnet.nonlinear.shear import COLUMNS, ShearResult, shear_network, shear_run, strain_steps, summarize

#: a small, sparse network (1114 dofs) that stiffens 7x by gamma = 0.5
PARAMS = dict(L_over_lc=10.0, box=[2.2, 2.2], seed=2, lam=0.191)
STRAINS = np.concatenate([[0.0, 0.001, 0.002], np.arange(1, 11) * 0.05, [0.099, 0.101]])


@pytest.fixture(scope="module")
def sheared():
    net = make_periodic_network(PARAMS["L_over_lc"], PARAMS["box"], PARAMS["seed"], lam=PARAMS["lam"],
                                min_segment=BULK_MIN_SEGMENT)
    order = np.argsort(STRAINS)
    res = shear_network(net, STRAINS[order])
    assert res.status == "ok", res.reason
    return net, res, STRAINS[order]


def test_zero_strain_modulus_and_stretch_fraction_are_the_linear_bulk_ones(sheared):
    net, res, g = sheared
    lin = elastic_tensor(net)
    assert abs(res.values["modulus"][0] - lin.C[2, 2]) < 1e-8 * lin.C[2, 2]
    assert abs(res.values["sfrac"][0] - lin.sfrac[2]) < 1e-8
    assert res.values["stress"][0] == 0 and res.values["energy"][0] == 0


def test_first_small_step_modulus_within_2_percent_of_linear_G(sheared):
    net, res, g = sheared
    G = elastic_tensor(net).C[2, 2]
    k = np.searchsorted(g, 0.001)
    assert abs(res.values["modulus"][k] / G - 1) < 0.02
    # and the secant stress / strain too
    assert abs(res.values["stress"][k] / g[k] / G - 1) < 0.02


def test_stress_is_the_image_force_virial(sheared):
    net, res, g = sheared
    s, img = res.values["stress"][1:], res.values["stress_image"][1:]
    # an identity at equilibrium: it holds to the relative residual force (1e-8)
    np.testing.assert_allclose(img, s, rtol=1e-8)


def test_consistent_tangent_matches_finite_differences_of_stress(sheared):
    net, res, g = sheared
    i = np.searchsorted(g, 0.1)
    fd = (res.values["stress"][i + 1] - res.values["stress"][i - 1]) / (g[i + 1] - g[i - 1])
    assert abs(fd / res.values["modulus"][i] - 1) < 1e-3


def test_work_integral_of_stress_equals_stored_energy(sheared):
    net, res, g = sheared
    s, m = res.values["stress"], res.values["modulus"]
    h = np.diff(g)
    # cubic Hermite rule: exact for a cubic stress between steps
    work = np.cumsum(h / 2 * (s[1:] + s[:-1]) + h ** 2 / 12 * (m[:-1] - m[1:]))
    W = res.values["energy"][1:]
    # the issue asks 2 %; measured 4.2e-3 (seed 2, auto: segments buckle inside the long
    # 0.002 -> 0.05 step, where the cubic rule sees no sign of it), 4e-4 before (seed 1, one element)
    assert np.all(np.abs(work / W - 1) < 1e-2)


def test_network_stiffens(sheared):
    net, res, g = sheared
    G = res.values["modulus"][0]
    assert res.values["modulus"][-1] > 2 * G
    assert res.values["sfrac"][-1] > res.values["sfrac"][0]
    # sheared fibre networks pull their plates together: sigma_yy > 0 (tension)
    assert res.values["normal_stress"][-1] > 0


def test_failed_networks_are_counted_not_averaged():
    g = strain_steps(0.1, 2)
    ok = ShearResult(1, "ok", g, {k: np.array([0.0, 1.0, 2.0]) for k in
                                  ("stress", "modulus", "energy", "normal_stress", "sfrac", "stress_image")})
    bad = ShearResult(2, "failed", g, {k: np.full(3, 99.0) for k in ok.values})
    summ = summarize([ok, bad])
    assert summ["n_valid"] == 1 and summ["status"] == {"ok": 1, "failed": 1}
    np.testing.assert_array_equal(summ["table"][:, COLUMNS.index("stress")], [0, 1, 2])
    assert np.all(np.isnan(summ["table"][:, COLUMNS.index("stress_se")]))


def test_same_network_as_bulk_and_no_cluster_is_a_status():
    r = shear_run(4.0, [2.1, 2.1], 3, strain_steps(0.1, 1), lam=0.191)
    assert r.status == "no-spanning-cluster" and not r.valid


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "femnet", "shear", *args], capture_output=True, text=True)


def test_cli_table_columns_and_rows():
    p = _cli("--L-over-lc", "10", "--lambda-over-L", "0.191", "--box", "2.2", "-n", "1", "--seed", "1",
             "--strain-max", "0.1", "--steps", "2", "--spacing", "linear", "--csv")
    assert p.returncode == 0, p.stderr
    lines = p.stdout.strip().splitlines()
    assert lines[0] == "strain,stress,stress_se,modulus,modulus_se,energy,normal_stress,sfrac"
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    np.testing.assert_allclose(rows[:, 0], [0, 0.05, 0.1])
    assert "Newton iterations per step" in p.stderr


def test_log_spacing_is_geometric_from_log_from():
    g = strain_steps(0.5, 4, "log")
    np.testing.assert_allclose(g, [0, 1e-5, 1e-5 * 50000 ** (1 / 3), 1e-5 * 50000 ** (2 / 3), 0.5])
    np.testing.assert_allclose(strain_steps(0.5, 2, "log", 0.02), [0, 0.02, 0.5])
    np.testing.assert_array_equal(strain_steps(0.5, 1, "log"), [0, 0.5])


def _rows(stdout):
    return np.array([[float(v) for v in line.split(",")] for line in stdout.strip().splitlines()[1:]])


def test_cli_default_grid_first_step_modulus_is_the_bulk_G_within_2_percent():
    """The issue's criterion on the command lines themselves: femnet bulk and femnet shear
    with the same arguments, the shear's default (geometric) strain grid.  Also at
    full density (L/l_c 29.1): K = 0.9986 G at 1e-4 (lambda/L 0.191, box 3) and
    1.0045 G at the default first step 1e-5 (lambda/L 0.412, box 2.2; docs/nonlinear.md,
    too slow for a test)."""
    same = ["--L-over-lc", "10", "--lambda-over-L", "0.191", "--box", "2.2", "-n", "2", "--seed", "1"]
    bulk = subprocess.run([sys.executable, "-m", "femnet", "bulk", *same, "--csv"], capture_output=True,
                          text=True)
    assert bulk.returncode == 0, bulk.stderr
    lines = bulk.stdout.strip().splitlines()
    G = float(lines[-1].split(",")[lines[0].split(",").index("G")])         # the mean row
    p = _cli(*same, "--strain-max", "0.5", "--steps", "4", "--csv")
    assert p.returncode == 0, p.stderr
    rows = _rows(p.stdout)
    k = COLUMNS.index("modulus")
    assert abs(rows[0, k] / G - 1) < 1e-5                  # gamma = 0 (6 printed digits)
    assert rows[1, 0] == pytest.approx(1e-5)                # default: geometric from 0.5 / 50000
    assert abs(rows[1, k] / G - 1) < 0.02


@pytest.mark.parametrize("args", [["--box", "1.9"], ["--steps", "0"], ["--strain-max", "-1"], ["-n", "0"],
                                  ["--workers", "0"], ["--spacing", "linear", "--log-from", "0.01"],
                                  ["--spacing", "log", "--log-from", "0.6"]])
def test_cli_bad_input_is_one_line(args, capsys):
    from femnet.cli import main
    assert main(["shear", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("femnet: error:") and len(err.strip().splitlines()) == 1


def test_example_tiny(tmp_path):
    from pathlib import Path
    script = Path(__file__).resolve().parents[1] / "examples" / "11_strain_stiffening.py"
    p = subprocess.run([sys.executable, str(script), "-o", str(tmp_path), "--lc", "10", "--lam", "0.191",
                        "--n", "1", "--box", "2.2", "--steps", "2", "--strain-max", "0.1"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    tab = np.loadtxt(tmp_path / "stiffening.csv", delimiter=",", skiprows=1)
    assert tab.shape == (3, 2 + len(COLUMNS) + 4)
    for name in ("modulus", "stress", "sfrac", "normal"):
        assert (tmp_path / f"stiffening_{name}.png").stat().st_size > 1000
    # --from-csv runs nothing and plots the same rows again (twice listed: joined)
    out = tmp_path / "joined"
    p = subprocess.run([sys.executable, str(script), "-o", str(out), "--from-csv",
                        str(tmp_path / "stiffening.csv"), str(tmp_path / "stiffening.csv")],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    np.testing.assert_array_equal(np.loadtxt(out / "stiffening.csv", delimiter=",", skiprows=1),
                                  np.vstack([tab, tab]))
    assert (out / "stiffening_modulus.png").stat().st_size > 1000


def test_workers_give_the_serial_results():
    from femnet.nonlinear.shear import shear_ensemble
    g = strain_steps(0.05, 1)
    kw = dict(lam=0.191)
    serial = shear_ensemble(10.0, [2.2, 2.2], 2, 5, g, workers=1, **kw)
    parallel = shear_ensemble(10.0, [2.2, 2.2], 2, 5, g, workers=2, **kw)
    for a, b in zip(serial, parallel):
        assert a.seed == b.seed and a.status == b.status
        for k in a.values:
            np.testing.assert_array_equal(a.values[k], b.values[k])


def test_network_whose_saddle_step_was_too_short_runs_through():
    """L/l_c 10, box 2.2, seed 1: a straight segment of 0.54 L past its Euler load is a
    saddle at gamma = 0.242.  The step off it was scaled by the frame's shortest element
    (8e-4 L, the buckling segment's elements are 0.14 L): the potential fell by 2e-11 of
    itself, Newton crawled back and the curve failed at gamma = 0.24 (residual 1.1e-8).
    Scaled by the element the mode moves, it runs to gamma = 0.5."""
    net = make_periodic_network(10.0, [2.2, 2.2], 1, lam=0.191, min_segment=BULK_MIN_SEGMENT)
    res = shear_network(net, np.sort(STRAINS))
    assert res.status == "ok", res.reason
    assert np.all(np.diff(res.values["energy"]) > 0)


def test_minimisation_iterates_on_while_it_still_converges(monkeypatch):
    """The minimisation's iteration budget (4 max_iter) grows while the potential or the
    residual still falls (a buckled segment snapping over a fold takes ~150 iterations:
    femnet.nonlinear.newton.MAX_EXTEND).  With max_iter = 2 and no halvings, every
    step needs more than the base budget of 8: it converges to the default curve with
    the extension and fails without it."""
    import femnet.nonlinear.newton as nm
    from femnet.nonlinear.newton import NewtonOptions
    net = make_periodic_network(PARAMS["L_over_lc"], PARAMS["box"], PARAMS["seed"], lam=PARAMS["lam"],
                                min_segment=BULK_MIN_SEGMENT)
    g = np.array([0.0, 0.05, 0.1, 0.2])
    tight = NewtonOptions(on_indefinite="shift", modified=True, max_iter=2, max_cuts=0)
    ref, res = shear_network(net, g), shear_network(net, g, tight)
    assert res.status == "ok", res.reason
    assert np.all(res.iterations > 8)
    np.testing.assert_allclose(res.values["stress"], ref.values["stress"], rtol=1e-7)
    monkeypatch.setattr(nm, "MAX_EXTEND", 1)
    assert shear_network(net, g, tight).status == "failed"


@pytest.mark.slow
def test_split_segments_snapping_over_a_fold_do_not_stall_the_curve():
    """L/l_c 20, lambda/L 0.412, box 2.2, seed 1, 2 elements per segment (the study's
    point, docs/nonlinear.md): at gamma = 0.1008 a group of bowed segments snaps to
    its other side, ~150 Newton iterations; with the former fixed budget of 120 every
    try failed there after the halvings ("Newton did not converge between load
    factors 0.100803 and 0.100845")."""
    strains = strain_steps(0.3, 12, "log", 1e-3)[:11]            # to gamma = 0.106
    res = shear_run(20.0, (2.2, 2.2), 1, strains, lam=0.412, segment_elements=2)
    assert res.status == "ok", res.reason
    assert np.all(np.isfinite(res.values["modulus"])) and res.values["stress"][-1] > 0
