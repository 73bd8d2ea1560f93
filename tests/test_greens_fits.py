"""Decay-form fits (exp, power, exp x power) and the greens example, run tiny."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from femnet.analysis.fits import fit_forms, fit_windows, local_decay_lengths, log_slope, model

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def replicas(y, rel=0.02, J=33, seed=0):
    """Jackknife-like replicates whose spread gives an SE of ``rel * |y|``."""
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((J - 1, len(y)))
    z -= z.mean(axis=0)
    z /= np.sqrt((J - 2) / (J - 1) * np.sum(z * z, axis=0))
    return np.vstack([y, y + rel * np.abs(y) * z])


@pytest.mark.parametrize("form,truth", [("exp", dict(xi=0.3)), ("power", dict(p=1.7)),
                                        ("exp_power", dict(xi=0.5, p=0.8))])
def test_each_form_recovers_its_parameters_and_wins(form, truth):
    r = np.linspace(0.05, 2.0, 40)
    y = 2.0 * r ** -truth.get("p", 0.0) * np.exp(-r / truth.get("xi", np.inf))
    reps = replicas(y)
    rng = np.random.default_rng(1)
    reps[0] = y * (1 + 0.02 * rng.standard_normal(len(y)))       # noisy full-data row
    f = fit_forms(r, reps, 0.1, 1.5)
    for k, v in truth.items():
        assert abs(f[form][k] - v) < 5 * f[form][k + "_se"] + 0.05 * v, (k, f[form])
    assert f["best"] == form
    if form != "exp_power":
        other = "power" if form == "exp" else "exp"
        assert f[other]["chi2_dof"] > 10 * f[form]["chi2_dof"]
    np.testing.assert_allclose(model(form, f[form]["coef"], r[f["bins"]]), np.abs(y[f["bins"]]), rtol=0.1)
    assert f["exp"]["n_bins"] == np.sum((r >= 0.1) & (r <= 1.5))


def noisy(y, rel=0.02, seed=1):
    reps = replicas(y, rel, seed=seed)
    reps[0] = y * (1 + rel * np.random.default_rng(seed + 100).standard_normal(len(y)))
    return reps


def test_window_systematics_vanish_for_one_exponential():
    r = np.arange(0.025, 3.0, 0.05)
    y = 2.0 * np.exp(-r / 0.3)
    f = fit_forms(r, replicas(y), 0.191, 1.5)
    assert f["exp"]["windows"] == [list(w) for w in fit_windows(0.191, 1.5)] == [
        [0.191, 1.5], [0.382, 1.5], [0.191, 1.0]]
    np.testing.assert_allclose(f["exp"]["xi_by_window"], 0.3, rtol=1e-12)
    assert f["exp"]["xi_sys"] < 1e-12 and f["exp_power"]["p_sys"] < 1e-9
    assert f["exp"]["xi_shift_se"][0] == 0 and f["exp"]["xi_shift_se"][1] > 0
    # with noise in the full data too the window changes are noise: within a few paired errors
    g = fit_forms(r, noisy(y), 0.191, 1.5)["exp"]
    assert g["xi_sys"] < 4 * max(g["xi_shift_se"][1:])
    assert g["xi_sys"] == max(abs(x - g["xi"]) for x in g["xi_by_window"][1:])


@pytest.mark.parametrize("p", [1.0, -1.0])
def test_window_dependence_of_exponential_times_power_has_the_right_sign(p):
    """A r^-p exp(-r/xi): the local rate p/r + 1/xi falls outwards for p > 0, so
    cutting the inner end lengthens xi and cutting the outer end shortens it
    (reversed for p < 0), far beyond the paired errors; exp x power itself has
    no window dependence."""
    r = np.arange(0.025, 3.0, 0.05)
    y = 2.0 * r ** -p * np.exp(-r / 0.4)
    f = fit_forms(r, noisy(y, 0.005), 0.191, 1.5)
    full, inner_cut, outer_cut = f["exp"]["xi_by_window"]
    assert np.sign(inner_cut - full) == np.sign(full - outer_cut) == np.sign(p)
    assert f["exp"]["xi_sys"] > 20 * max(f["exp"]["xi_shift_se"][1:])
    ep = f["exp_power"]
    assert abs(ep["xi"] - 0.4) < 5 * ep["xi_se"] and abs(ep["p"] - p) < 5 * ep["p_se"]
    assert ep["xi_sys"] < 4 * max(ep["xi_shift_se"][1:])           # its window changes are noise


def test_local_decay_length_follows_the_local_rate():
    r = np.arange(0.025, 3.0, 0.05)
    xi, p = 0.4, 1.0
    y = -(2.0 * r ** -p * np.exp(-r / xi))                 # sign does not matter
    loc = local_decay_lengths(r, replicas(y, 0.01), width=0.15)     # 3 bins per window
    inner = (r > 0.3) & (r < 2.9)            # a 3-point slope of log r is good to h^2 / 3 r^2 there
    np.testing.assert_allclose(loc["xi"][inner], 1 / (p / r[inner] + 1 / xi), rtol=0.01)
    assert np.all(np.isnan(loc["xi"][[0, -1]]))            # edge windows hold 2 bins only
    assert np.all(loc["xi_se"][inner] > 0) and np.all(loc["n_bins"][inner] == 3)
    one = local_decay_lengths(r, replicas(np.exp(-r / xi)), width=0.5)
    np.testing.assert_allclose(one["xi"][5:-5], xi, rtol=1e-10)
    np.testing.assert_allclose(one["rate"][5:-5], 1 / xi, rtol=1e-10)
    # a sign change inside the window: no decay length there
    z = np.cos(np.pi * r)
    bad = local_decay_lengths(r, replicas(z, 0.001), width=0.3)
    assert np.isnan(bad["xi"][np.argmin(abs(r - 0.5))])
    growing = local_decay_lengths(r, replicas(np.exp(r)), width=0.3)
    assert np.all(np.isinf(growing["xi"][3:-3])) and np.allclose(growing["rate"][3:-3], -1)


def test_log_slope_recovers_an_exponent():
    x = np.array([1 / 10, 1 / 15, 1 / 20, 1 / 40])
    y = 1.7 * x ** 0.5
    a, a_se = log_slope(x, y, 0.01 * y)
    assert a == pytest.approx(0.5, abs=1e-12) and 0 < a_se < 0.05
    assert np.isnan(log_slope(x[:1], y[:1], y[:1])[0])


def test_exponential_matches_ensemble_decay_lengths(tmp_path):
    """The exp form is the disc report's decay_lengths fit (same bins, same weights)."""
    from femnet.ensemble.analysis import Ensemble
    from femnet.cli import main
    p = str(tmp_path / "g.h5")
    assert main(["greens", "--L-over-lc", "15", "--box", "2.5", "-n", "6", "--sources", "6",
                 "--seed", "2", "--batches", "6", "--workers", "1", "-q", "--no-dipole", "-o", p]) == 0
    e = Ensemble.load(p)
    dec = e.decay_lengths(names=("g_r_4", "g_n_0"))
    reps = e.mode_replicates()
    for k, d in dec.items():
        f = fit_forms(e.r, reps[k], e.lam, e.fit_r_max)["exp"]
        assert f["n_bins"] == d["n_bins"]
        if d["n_bins"] >= 3:
            np.testing.assert_allclose(f["xi"], d["xi"], rtol=1e-10)
            np.testing.assert_allclose(f["xi_by_window"], d["xi_by_window"], rtol=1e-10)
            assert d["windows"] == [[e.lam, e.fit_r_max], [2 * e.lam, e.fit_r_max],
                                    [e.lam, e.fit_r_max * 2 / 3]]
    assert np.isnan(e.modes()["h_r_0"][0]).all()            # --no-dipole: dipole modes are NaN


@pytest.mark.slow
def test_example_10_tiny(tmp_path):
    pytest.importorskip("matplotlib")
    runs, out = tmp_path / "runs", tmp_path / "figs"
    env = dict(os.environ, PYTHONPATH=ROOT)
    subprocess.run([sys.executable, os.path.join(ROOT, "examples", "10_greens_function.py"),
                    "--runs", str(runs), "--out", str(out), "--box", "2.5", "--networks", "3",
                    "--sources", "4", "--bulk", "2"], check=True, env=env, cwd=tmp_path)
    names = sorted(os.listdir(out))
    assert [n for n in names if n.startswith("fig2")] == [
        "fig21_greens_xi_vs_lambda.png", "fig22_greens_modes_loglin.png",
        "fig23_greens_continuum.png", "fig24_greens_energy_density.png"]
    s = json.load(open(out / "greens_summary.json"))
    assert len(s["points"]) == 5
    v = s["points"]["W2.5_Lc29.1_lam0.191"]
    assert v["n_done"] == 3 and v["sources"] == 12 and v["window"] == [0.191, 0.625]
    assert 0 < v["nu"] < 1 and v["G"] > 0


def test_example_12_tiny(tmp_path):
    pytest.importorskip("matplotlib")
    runs, out = tmp_path / "runs", tmp_path / "figs"
    env = dict(os.environ, PYTHONPATH=ROOT)
    res = subprocess.run([sys.executable, os.path.join(ROOT, "examples", "12_greens_density_series.py"),
                          "--runs", str(runs), "--out", str(out), "--box", "2.5", "--densities", "12", "15",
                          "--networks", "3", "--sources", "4"], check=True, env=env, cwd=tmp_path,
                         capture_output=True, text=True)
    assert sorted(n for n in os.listdir(out) if n.startswith("fig")) == [
        "fig25_greens_local_xi.png", "fig26_greens_xi_vs_density.png"]
    assert "beta ± stat ± sys" in res.stdout
    s = json.load(open(out / "greens_density_summary.json"))
    assert [p["L_over_lc"] for p in s["points"]] == [12, 15]
    p = s["points"][1]
    assert p["n_done"] == 3 and p["sources"] == 12
    np.testing.assert_allclose(p["window"], [0.191, 0.625])
    np.testing.assert_allclose(p["fits"]["g_r_4"]["exp"]["windows"],
                               [[0.191, 0.625], [0.382, 0.625], [0.191, 0.625 * 2 / 3]])
    assert len(p["local"]["g_r_4"]["xi"]) == len(p["local"]["g_r_4"]["r"]) == 25
    b = s["exponents"]["g_r_4"]["exp"]
    assert len(b["beta_by_window"]) == 3 and "beta_sys" in b
