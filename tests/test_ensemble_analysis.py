"""Analysis of ensemble files: exact recovery of synthetic fields through the
whole grid + fit path, decay lengths, symmetry of a real ensemble, mu_aff."""

from types import SimpleNamespace

import numpy as np
import pytest

from femnet.analysis.modes import fit_monopole
from femnet.ensemble import Grid, Store, bin_response, make_params, run_ensemble
from femnet.ensemble.analysis import Ensemble
from femnet.network.model import Network

MS = (0, 2, 4)


def g_scalar(coef, theta):
    """g(theta) = c0 + 2 sum_m c_m cos(m theta), written out independently."""
    return coef[0] + 2 * coef[1] * np.cos(2 * theta) + 2 * coef[2] * np.cos(4 * theta)


def synthetic_fields(theta, r, gc, hc):
    """n-frame G (k,2,2) and dipole D (k,2) from known modes (values may depend on r)."""
    c, s = np.cos(theta), np.sin(theta)
    rr = np.stack([np.stack([c * c, c * s], -1), np.stack([c * s, s * s], -1)], -2)
    nn = np.array([[1.0, 0.0], [0.0, 0.0]])
    g = {k: g_scalar(v(r), theta) for k, v in gc.items()}
    G = g["g_r"][:, None, None] * rr + g["g_n"][:, None, None] * nn + g["g_f"][:, None, None] * np.eye(2)
    h = {k: g_scalar(v(r), theta) for k, v in hc.items()}
    D = h["h_r"][:, None] * np.stack([c * c, s * c], -1) + h["h_n"][:, None] * np.array([1.0, 0.0])
    return G, D


def fake_network(grid, phi, rng, per_cell=2, at_centre_radius=False):
    """Nodes at the angular centres of every polar cell, rotated by the axis angle phi."""
    th = np.repeat(grid.theta_centres()[None, :], grid.nr, 0)
    e = grid.r_edges()
    r = np.repeat(grid.r_centres()[:, None], grid.nt, 1)
    th, r = np.repeat(th.ravel(), per_cell), np.repeat(r.ravel(), per_cell)
    if not at_centre_radius:
        ir = np.repeat(np.arange(grid.nr).repeat(grid.nt), per_cell)
        r = e[ir] + (0.1 + 0.8 * rng.random(len(r))) * (e[ir + 1] - e[ir])
    xy_n = np.column_stack([r * np.cos(th), r * np.sin(th)])
    Rm = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    pts = np.vstack([[0.0, 0.0], xy_n @ Rm.T, [[grid.R, 0.0]]])
    n = len(pts)
    segs = np.column_stack([np.zeros(n - 1, int), np.arange(1, n)])
    boundary = np.zeros(n, bool)
    boundary[-1] = True
    net = Network(points=pts, segments=segs, filament=np.zeros(n - 1, int), boundary=boundary,
                  filament_angle=np.array([phi, phi + 1.0]), R=grid.R, origin=0,
                  origin_filaments=np.array([0, 1]), l_c=0.03)
    return net, th, r, Rm


def add_synthetic(store, i, gc, hc, rng, phi=None, scale=1.0, **kw):
    grid = store.grid
    phi = rng.uniform(0, 2 * np.pi) if phi is None else phi
    net, th, r, Rm = fake_network(grid, phi, rng, **kw)
    G, D = synthetic_fields(th, r, gc, hc)
    Glab = np.zeros((net.n_nodes, 2, 2))
    Dlab = np.zeros((net.n_nodes, 2))
    Glab[1:-1] = scale * np.einsum("ab,kbj->kaj", Rm, G)     # rotate the component index
    Dlab[1:-1] = scale * D @ Rm.T
    m = net.n_segments
    sol = lambda u, e: SimpleNamespace(displacement=u, stretch_energy=np.full(m, e),  # noqa: E731
                                       bend_energy=np.full(m, 2 * e), energy=3 * e * m)
    sols = [sol(Glab[:, :, 0], 1.0), sol(Glab[:, :, 1], 2.0), sol(Dlab, 3.0)]
    store.add(i, bin_response(net, sols, grid))


def synthetic_store(tmp_path, n=6, nr=6, nt=32, **kw):
    p = make_params(29.1, 1.0, 0, lam=0.191, nr=nr, nt=nt, nc=8, n_batches=4)
    return Store(str(tmp_path / "syn.h5"), p)


GC = {"g_r": lambda r: np.stack([0.7 + 0 * r, -0.2 + r, 0.05 + 0 * r]),
      "g_n": lambda r: np.stack([-0.3 * np.exp(-r), 0.1 + 0 * r, -0.02 + 0 * r]),
      "g_f": lambda r: np.stack([1.1 - r, 0.15 * np.exp(-3 * r), 0.03 + 0 * r])}
HC = {"h_r": lambda r: np.stack([0.4 + 0 * r, -0.25 + 0 * r, 0.06 * r]),
      "h_n": lambda r: np.stack([-0.1 + 0 * r, 0.2 + 0 * r, 0.01 + 0 * r])}


def test_fit_recovers_synthetic_modes_exactly(tmp_path):
    """Known modes -> lab-frame nodal fields of randomly oriented networks ->
    polar grid -> store -> file -> fit: every mode back to rounding, zero residual."""
    rng = np.random.default_rng(0)
    store = synthetic_store(tmp_path)
    # exact: modes constant in r within a bin is not needed because r enters only
    # through per-node values; we evaluate at the bin-centre radius for exactness
    for i in range(6):
        add_synthetic(store, i, GC, HC, rng, at_centre_radius=True)
    store.save()
    ens = Ensemble.load(store.path)
    modes = ens.modes()
    r = ens.r
    mu = ens.mu_aff
    for fields in (GC, HC):
        for name, f in fields.items():
            want = f(r)
            for k, m in enumerate(MS):
                got = modes[f"{name}_{m}"][0]
                np.testing.assert_allclose(got, mu * want[k], rtol=0, atol=1e-10)
                assert np.all(modes[f"{name}_{m}"][1] < 1e-10)     # all networks identical
    assert np.all(modes["resid_g"][0] < 1e-10) and np.all(modes["resid_h"][0] < 1e-10)
    # energies: each segment (midpoint bin) carries 1+2, 2+4, 3+6 and stretch fraction 1/3
    en = ens.energy()
    inner = np.isfinite(en["sfrac_par"][0])          # segments end at the origin
    assert inner.sum() >= 3
    np.testing.assert_allclose(en["sfrac_par"][0][inner], 1 / 3)
    np.testing.assert_allclose(en["sfrac_perp"][0][inner], 1 / 3)
    m = ens.grid.nr * ens.grid.nt * 2 + 1                 # segments per fake network
    total = np.nansum(en["rhoE_perp"][0] * ens.grid.annulus_areas()) * ens.n_ok
    np.testing.assert_allclose(total, 6 * m * (2.0 + 4.0))


def test_fit_with_random_radii_close(tmp_path):
    """Nodes spread over each bin: modes equal the bin-average of the truth."""
    rng = np.random.default_rng(1)
    store = synthetic_store(tmp_path)
    const = {k: (lambda v: (lambda r: np.stack([v[0] + 0 * r, v[1] + 0 * r, v[2] + 0 * r])))(v)
             for k, v in {"g_r": (0.5, 0.1, -0.05), "g_n": (0.2, -0.1, 0.0),
                          "g_f": (1.0, 0.05, 0.02)}.items()}
    hconst = {"h_r": const["g_r"], "h_n": const["g_n"]}
    for i in range(4):
        add_synthetic(store, i, const, hconst, rng)
    modes = Ensemble(store).modes()
    np.testing.assert_allclose(modes["g_f_2"][0], store.derived["mu_aff"] * 0.05, atol=1e-10)
    np.testing.assert_allclose(modes["h_r_0"][0], store.derived["mu_aff"] * 0.5, atol=1e-10)


def test_decay_length_of_synthetic_exponential(tmp_path):
    rng = np.random.default_rng(2)
    store = synthetic_store(tmp_path, nr=20)
    xi = 0.2
    gc = dict(GC, g_f=lambda r: np.stack([1.0 - r, 0.3 * np.exp(-r / xi), 0 * r]),
              g_n=lambda r: np.stack([-0.2 * np.exp(-r / xi), 0 * r, 0 * r]))
    for i in range(16):
        add_synthetic(store, i, gc, HC, rng, scale=1 + 0.2 * rng.standard_normal(),
                      at_centre_radius=True)
    d = Ensemble(store).decay_lengths(names=("g_f_2", "g_n_0"))
    for name in ("g_f_2", "g_n_0"):
        assert d[name]["n_bins"] >= 10
        assert d[name]["xi"] == pytest.approx(xi, rel=1e-8)
        assert d[name]["xi_over_lambda"] == pytest.approx(xi / 0.191, rel=1e-8)
        assert d[name]["xi_se"] < 1e-6
        # one exponential: the same xi in every window of the documented set
        np.testing.assert_allclose(d[name]["windows"], [[0.191, 0.809], [0.382, 0.809], [0.191, 0.809 * 2 / 3]])
        np.testing.assert_allclose(d[name]["xi_by_window"], xi, rtol=1e-8)
        assert d[name]["xi_sys"] < 1e-8


def test_modes_json_window_systematics_of_exponential_times_power(tmp_path, capsys):
    """``femnet modes --json`` on A r^-p exp(-r/xi): the local decay rate p/r + 1/xi
    falls outwards, so [2 lambda, hi] fits a longer and [lambda, 2 hi/3] a shorter xi
    than [lambda, hi]; xi_sys is the larger change, and it is not noise."""
    import json

    from femnet.cli import main
    rng = np.random.default_rng(3)
    store = synthetic_store(tmp_path, nr=20)
    gc = dict(GC, g_r=lambda r: np.stack([0.7 + 0 * r, 0 * r, 0.4 * np.exp(-r / 0.3) / r]))
    for i in range(8):
        add_synthetic(store, i, gc, HC, rng, scale=1 + 0.2 * rng.standard_normal(),
                      at_centre_radius=True)
    store.save()
    assert main(["modes", store.path, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)["decay_lengths"]["g_r_4"]
    full, inner_cut, outer_cut = d["xi_by_window"]
    assert inner_cut > full > outer_cut
    assert d["xi_sys"] == pytest.approx(max(inner_cut - full, full - outer_cut), rel=1e-12)
    assert d["xi_sys"] > 100 * max(d["xi_shift_se"][1:])          # paired error: the shift is not noise
    np.testing.assert_allclose(d["windows"], [[0.191, 0.809], [0.382, 0.809], [0.191, 0.809 * 2 / 3]])
    assert main(["modes", store.path]) == 0
    assert "sys" in capsys.readouterr().out


@pytest.fixture(scope="module")
def real(tmp_path_factory):
    path = tmp_path_factory.mktemp("real") / "real.h5"
    p = make_params(29.1, 0.5, 11, lam=0.191, nr=6, nt=32, nc=8, n_batches=16)
    run_ensemble(str(path), 48, p, workers=2, progress=False)
    return Ensemble.load(path)


def zscores(val, se):
    ok = np.isfinite(val) & np.isfinite(se) & (se > 0)
    return np.abs(val[ok] / se[ok])


def test_forbidden_terms_vanish_within_errors(real):
    """theta <-> -theta makes G00, G11, D0 pure cosine and G01, G10, D1 pure sine;
    n <-> -n removes odd m.  All forbidden Fourier terms vanish within errors."""
    gm = real.general_modes(m_max=4)
    cos, cos_se = gm["cos"]
    sin, sin_se = gm["sin"]
    even_comp, odd_comp = [0, 3, 4], [1, 2, 5]
    odd_m = [1, 3]
    forbidden = [zscores(sin[:, even_comp][..., 1:], sin_se[:, even_comp][..., 1:]),
                 zscores(cos[:, odd_comp], cos_se[:, odd_comp]),
                 zscores(cos[:, even_comp][..., odd_m], cos_se[:, even_comp][..., odd_m]),
                 zscores(sin[:, odd_comp][..., odd_m], sin_se[:, odd_comp][..., odd_m])]
    z = np.concatenate(forbidden)
    assert len(z) > 100
    assert np.mean(z < 3) > 0.9 and np.median(z) < 1.5
    # while the allowed leading terms are clearly resolved
    allowed = zscores(cos[:, [0, 3]][..., 0], cos_se[:, [0, 3]][..., 0])
    assert np.max(allowed) > 5


def test_odd_g_modes_vanish_within_errors(real):
    mean, cnt = real.cell_means()
    theta = np.broadcast_to(real.grid.theta_centres(), cnt.shape)
    G = real.mu_aff * mean[..., :4].reshape(mean.shape[:-1] + (2, 2))
    fit = fit_monopole(theta, G, weights=cnt, ms=(0, 1, 2, 3, 4))
    from femnet.ensemble.analysis import jackknife_se
    z = []
    for name in ("g_r", "g_n", "g_f"):
        for m in (1, 3):
            v = fit.column(name, m)
            z.append(zscores(v[0], jackknife_se(v)))
    z = np.concatenate(z)
    assert np.mean(z < 3) > 0.85


def test_mu_aff_formula_matches_networks(real):
    aff = real.affine_check()
    G, se = aff["G_in"]
    assert abs(G - real.mu_aff) < 4 * se + 0.05 * real.mu_aff
    assert aff["l_c_measured"][0] == pytest.approx(real.l_c, rel=0.1)


def test_energy_density_adds_up(real):
    en = real.energy()
    from femnet.ensemble.grid import SCALAR_FIELDS
    tot = real.store.scalars.sum(0)
    for key, field in (("rhoE_par", "E_par"), ("rhoE_perp", "E_perp"), ("rhoE_dip", "E_dip")):
        e = np.sum(en[key][0] * real.grid.annulus_areas()) * real.n_ok
        assert e == pytest.approx(tot[SCALAR_FIELDS.index(field)], rel=1e-10)
    assert np.all((en["sfrac_perp"][0] >= 0) & (en["sfrac_perp"][0] <= 1))
    assert np.all(en["rhoE_par"][1] > 0)


def test_grid_bins():
    g = Grid(R=1.0, nr=4, nt=8)
    xy = np.array([[0.1, 0.0], [0.0, 0.3], [-0.6, -0.01], [0.99, -0.01], [1.0, 0.0]])
    idx = g.polar_index(xy)
    assert list(idx) == [0 * 8 + 0, 1 * 8 + 2, 2 * 8 + 4, 3 * 8 + 7, 3 * 8 + 0]
