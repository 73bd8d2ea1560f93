"""FE clamped disc vs verified closed forms: convergence and mode comparison."""

import subprocess
import sys

import numpy as np
import pytest

from femnet.continuum import greens as gr
from femnet.continuum.fem import annulus_error, fe_modes, solve_disc
from femnet.errors import FemnetError


def _slope(h, e):
    return np.polyfit(np.log(h), np.log(e), 1)[0]


@pytest.mark.parametrize("nu", [0.5, -0.2])
def test_monopole_converges_l2_annulus(nu):
    ns = np.array([8, 16, 32])
    errs = [annulus_error(solve_disc(nu, n_rings=n, cache_mesh=False),
                          lambda X, Y: gr.verified_monopole(X, Y, 1.0, nu)[..., :, 0], r0=0.1)
            for n in ns]
    rate = _slope(1.0 / ns, errs)
    assert rate > 2.5, (errs, rate)
    assert errs[-1] < 2e-4


def test_monopole_fe_rejects_printed():
    nu = 0.5
    s = solve_disc(nu, n_rings=16, cache_mesh=False)
    e_ok = annulus_error(s, lambda X, Y: gr.verified_monopole(X, Y, 1.0, nu)[..., :, 0])
    e_pr = annulus_error(s, lambda X, Y: gr.printed_monopole(X, Y, 1.0, nu)[..., :, 0])
    assert e_ok < 1e-3 and e_pr > 0.5


def test_monopole_modes_match_verified():
    nu, R, mu = 0.3, 2.0, 1.5
    s = solve_disc(nu, mu=mu, R=R, n_rings=32, cache_mesh=False)
    r = R * np.array([0.1, 0.3, 0.6, 0.9])
    fit = fe_modes(s, r)
    gr0, gf0 = gr.verified_g_modes(r, R, nu, mu)   # mu_aff = 1: fe_modes multiplies by mu
    np.testing.assert_allclose(fit.column("g_r", 0), gr0 * mu, rtol=2e-3)
    np.testing.assert_allclose(fit.column("g_f", 0), gf0 * mu, atol=2e-4)
    for name in ("g_r", "g_n", "g_f"):   # non-continuum modes vanish
        for m in (2, 4):
            assert np.all(np.abs(fit.column(name, m)) < 1e-4)
    assert np.all(np.abs(fit.column("g_n", 0)) < 1e-4)


def test_quadrupole_converges_to_clamped_not_naive():
    nu = 0.5
    exact = lambda X, Y: gr.verified_quadrupole(X, Y, 1.0, nu)
    naive = lambda X, Y: gr.verified_quadrupole(X, Y, 1.0, nu, kind="naive")
    ns = np.array([16, 32])
    errs = [annulus_error(solve_disc(nu, load="quadrupole", n_rings=n, cache_mesh=False),
                          exact, r0=0.2) for n in ns]
    assert errs[-1] < 5e-3 and errs[-1] < errs[0] / 3, errs
    s = solve_disc(nu, load="quadrupole", n_rings=32, cache_mesh=False)
    assert annulus_error(s, naive, r0=0.2) > 10 * errs[-1]
    r = np.array([0.2, 0.4, 0.6, 0.8])
    fit = fe_modes(s, r)
    hx = gr.verified_h_modes(r, 1.0, nu)
    for f, m in (("h_r", 0), ("h_r", 2), ("h_n", 0), ("h_n", 2)):
        np.testing.assert_allclose(fit.column(f, m), hx[f"{f}_{m}"], atol=2e-3 * np.abs(hx["h_r_0"]).max())


def test_dipole_is_clamped():
    nu = 0.5
    s = solve_disc(nu, load="dipole", n_rings=32, cache_mesh=False)
    e = annulus_error(s, lambda X, Y: gr.verified_dipole(X, Y, 1.0, nu), r0=0.2)
    en = annulus_error(s, lambda X, Y: gr.verified_dipole(X, Y, 1.0, nu, kind="naive"), r0=0.2)
    assert e < 2e-3 and en > 10 * e


def test_bad_parameters():
    with pytest.raises(FemnetError):
        gr.check_params(1.0)
    with pytest.raises(FemnetError):
        gr.check_params(0.2, R=0.0)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "femnet", "continuum", *args],
                          capture_output=True, text=True, timeout=120)


def test_cli_csv_contract():
    out = _cli("--nu", "0.5", "--R", "1", "--csv", "--nr", "5")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert lines[0].split(",") == ["r", "g_r_0_fe", "g_f_0_fe", "g_r_0_exact", "g_f_0_exact",
                                   "g_r_0_printed", "g_f_0_printed"]
    data = np.array([[float(v) for v in l.split(",")] for l in lines[1:]])
    assert data.shape == (5, 7) and np.all((data[:, 0] > 0) & (data[:, 0] < 1))
    np.testing.assert_allclose(data[:, 1], data[:, 3], atol=5e-4)
    out = _cli("--load", "dipole", "--csv", "--nr", "4")
    assert out.returncode == 0, out.stderr
    head = out.stdout.splitlines()[0].split(",")
    assert head[:5] == ["r", "h_r_0_fe", "h_r_2_fe", "h_n_0_fe", "h_n_2_fe"]
    assert "h_n_2_printed" in head and len(head) == 13
    bad = _cli("--nu", "1.5")
    assert bad.returncode == 2 and "error" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_example_runs_headless(tmp_path):
    import os
    from pathlib import Path
    script = Path(__file__).resolve().parents[1] / "examples" / "04_continuum_greens.py"
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, str(script), "-o", str(tmp_path), "--rings", "16"],
                         capture_output=True, text=True, timeout=120, env=env)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "continuum_greens.png").stat().st_size > 10000
