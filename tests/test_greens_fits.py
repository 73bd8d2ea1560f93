"""Decay-form fits (exp, power, exp x power) and the greens example, run tiny."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from femnet.greens.fits import fit_forms, model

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
    assert np.isnan(e.modes()["h_r_0"][0]).all()            # --no-dipole: dipole modes are NaN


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
