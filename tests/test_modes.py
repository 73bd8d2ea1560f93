"""Tests of the shared angular mode fits (femnet.analysis.modes)."""

import numpy as np
import pytest

from femnet.analysis.modes import (
    DIPOLE_FIELDS, MONOPOLE_FIELDS, dipole_basis, fit_amplitude, fit_dipole,
    fit_general, fit_monopole, monopole_basis)

MS = (0, 2, 4)


def _tensor_from_modes(theta, coef):
    """Independent construction of G from the ansatz, without the basis code."""
    c, s = np.cos(theta), np.sin(theta)
    rhat = np.stack([c, s], axis=-1)
    n = np.array([1.0, 0.0])
    g = {}
    for i, name in enumerate(MONOPOLE_FIELDS):
        cm = coef[..., i, :]
        g[name] = cm[..., None, 0] + 2 * np.sum(
            cm[..., None, 1:] * np.cos(theta[..., None] * np.array(MS[1:])), axis=-1)
    return (g["g_r"][..., None, None] * rhat[..., :, None] * rhat[..., None, :]
            + g["g_n"][..., None, None] * np.outer(n, n)
            + g["g_f"][..., None, None] * np.eye(2))


def _vector_from_modes(theta, coef):
    c, s = np.cos(theta), np.sin(theta)
    rhat = np.stack([c, s], axis=-1)
    h = []
    for i in range(2):
        cm = coef[..., i, :]
        h.append(cm[..., None, 0] + 2 * np.sum(
            cm[..., None, 1:] * np.cos(theta[..., None] * np.array(MS[1:])), axis=-1))
    return h[0][..., None] * rhat * c[..., None] + h[1][..., None] * np.array([1.0, 0.0])


def test_basis_shapes():
    th = np.zeros((3, 5))
    assert monopole_basis(th).shape == (3, 5, 4, 9)
    assert dipole_basis(th, ms=(0, 2)).shape == (3, 5, 2, 4)


def test_monopole_recovery_batched():
    rng = np.random.default_rng(1)
    nb, k = 7, 40
    coef = rng.normal(size=(nb, 3, 3))
    theta = rng.uniform(-np.pi, np.pi, size=(nb, k))
    w = rng.uniform(0.1, 3.0, size=(nb, k))
    G = _tensor_from_modes(theta, coef)
    fit = fit_monopole(theta, G, w, ms=MS)
    for i, name in enumerate(MONOPOLE_FIELDS):
        np.testing.assert_allclose(fit.coeffs[name], coef[:, i, :], atol=1e-12, rtol=0)
    assert np.all(fit.residual < 1e-12)
    np.testing.assert_allclose(fit.column("g_f", 2), coef[:, 2, 1], atol=1e-12)
    # two batch axes
    fit2 = fit_monopole(theta.reshape(7, 1, k), G.reshape(7, 1, k, 2, 2), w.reshape(7, 1, k))
    assert fit2.coeffs["g_r"].shape == (7, 1, 3)
    np.testing.assert_allclose(fit2.coeffs["g_r"][:, 0], coef[:, 0], atol=1e-12)


def test_monopole_detects_wrong_data():
    """A perturbed tensor must not be recovered: the test can fail."""
    rng = np.random.default_rng(2)
    coef = rng.normal(size=(3, 3))
    theta = rng.uniform(-np.pi, np.pi, 60)
    G = _tensor_from_modes(theta, coef)
    G[..., 0, 0] += 0.1 * np.cos(theta)       # odd m: not in the ansatz
    fit = fit_monopole(theta, G)
    assert fit.residual > 1e-3


def test_antisymmetric_part_goes_to_residual():
    rng = np.random.default_rng(3)
    k = 400
    coef = rng.normal(size=(3, 3))
    theta = np.linspace(-np.pi, np.pi, k, endpoint=False)   # uniform: exact orthogonality
    G = _tensor_from_modes(theta, coef)
    a = 0.3 + 0.2 * np.cos(2 * theta)
    anti = np.zeros((k, 2, 2))
    anti[:, 0, 1], anti[:, 1, 0] = a, -a
    fit = fit_monopole(theta, G + anti)
    # the antisymmetric part is orthogonal to every symmetric basis tensor,
    # sample by sample, so the coefficients are untouched
    for i, name in enumerate(MONOPOLE_FIELDS):
        np.testing.assert_allclose(fit.coeffs[name], coef[i], atol=1e-12)
    expect = np.linalg.norm(anti) / np.linalg.norm(G + anti)
    np.testing.assert_allclose(fit.residual, expect, rtol=1e-10)


def test_dipole_recovery_and_weights():
    rng = np.random.default_rng(4)
    nb, k = 5, 30
    coef = rng.normal(size=(nb, 2, 3))
    theta = rng.uniform(-np.pi, np.pi, size=(nb, k))
    w = rng.uniform(0.0, 2.0, size=(nb, k))
    w[:, :5] = 0.0
    u = _vector_from_modes(theta, coef)
    u[:, :5] += 100.0                           # junk in empty cells must be ignored
    fit = fit_dipole(theta, u, w)
    for i, name in enumerate(DIPOLE_FIELDS):
        np.testing.assert_allclose(fit.coeffs[name], coef[:, i], atol=1e-12)


def test_empty_bins_give_nan():
    rng = np.random.default_rng(5)
    theta = rng.uniform(-np.pi, np.pi, size=(3, 20))
    coef = rng.normal(size=(3, 2, 3))
    u = _vector_from_modes(theta, coef)
    w = np.ones((3, 20))
    w[1] = 0.0             # empty bin
    w[2, 2:] = 0.0         # two samples: too few for six unknowns
    fit = fit_dipole(theta, u, w)
    assert np.all(np.isfinite(fit.coeffs["h_r"][0]))
    assert np.all(np.isnan(fit.coeffs["h_r"][1:]))
    assert np.isnan(fit.residual[1]) and np.isfinite(fit.residual[0])


def test_fit_general_finds_sin_and_odd_terms():
    rng = np.random.default_rng(6)
    theta = rng.uniform(-np.pi, np.pi, size=(4, 50))
    a = rng.normal(size=(4, 2, 4))
    b = rng.normal(size=(4, 2, 4))
    b[..., 0] = 0
    m = np.arange(4)
    v = (np.einsum("bcm,bkm->bkc", a, np.cos(theta[..., None] * m))
         + np.einsum("bcm,bkm->bkc", b, np.sin(theta[..., None] * m)))
    out = fit_general(theta, v, m_max=3)
    np.testing.assert_allclose(out["cos"], a, atol=1e-12)
    np.testing.assert_allclose(out["sin"], b, atol=1e-12)
    assert np.all(out["sin"][..., 0] == 0)


def test_fit_amplitude():
    rng = np.random.default_rng(7)
    model = rng.normal(size=50)
    se = rng.uniform(0.5, 1.5, 50)
    data = 2.5 * model + 1e-3 * se * rng.normal(size=50)
    a, a_se = fit_amplitude(model, data, 1e-3 * se)
    assert abs(a - 2.5) < 5 * a_se + 1e-12 and a_se < 1e-3
    a0, _ = fit_amplitude(model, 2.5 * model)
    assert a0 == pytest.approx(2.5, rel=1e-14)
    a1, _ = fit_amplitude(np.r_[model, np.nan], np.r_[2.5 * model, 1.0])
    assert a1 == pytest.approx(2.5, rel=1e-14)
