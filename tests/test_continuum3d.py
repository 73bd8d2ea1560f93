"""3D periodic continuum Green's function: Ewald split, Kelvin limit, periodicity,
symmetry, an independent direct Fourier sum, Navier's equation, zero mean."""

import numpy as np
import pytest

from femnet.continuum.greens3d import fourier_greens3d, kelvin3d, periodic_greens3d
from femnet.errors import FemnetError

BOX = np.array([1.0, 1.1, 0.9])


@pytest.fixture(scope="module")
def pts():
    return np.random.default_rng(0).uniform(-0.5, 0.5, (200, 3)) * BOX


@pytest.mark.parametrize("nu", [0.25, -0.5, 0.45])
def test_independent_of_ewald_split(pts, nu):
    G = periodic_greens3d(pts, BOX, nu)
    scale = np.abs(G).max()
    for a in (0.07, 0.3):
        np.testing.assert_allclose(periodic_greens3d(pts, BOX, nu, split=a), G, rtol=0, atol=1e-13 * scale)
    # a longer tail changes nothing
    np.testing.assert_allclose(periodic_greens3d(pts, BOX, nu, tail=64.0), G, rtol=0, atol=1e-13 * scale)


def test_periodic_and_symmetric(pts):
    G = periodic_greens3d(pts, BOX, 0.3, mu=1.7)
    scale = np.abs(G).max()
    np.testing.assert_allclose(periodic_greens3d(pts + [2, -1, 3] * BOX, BOX, 0.3, mu=1.7), G, atol=1e-13 * scale)
    np.testing.assert_allclose(periodic_greens3d(-pts, BOX, 0.3, mu=1.7), G, atol=1e-13 * scale)   # G(-r) = G(r)
    np.testing.assert_allclose(G, np.swapaxes(G, -1, -2), atol=1e-15 * scale)                    # G_ij = G_ji
    np.testing.assert_allclose(periodic_greens3d(pts, BOX, 0.3, mu=3.4), G / 2, atol=1e-15 * scale)


def test_kelvin_near_field():
    """G = Kelvin + constant + O(r^2) near the source (the image field is even: no linear term)."""
    nu = 0.3
    rng = np.random.default_rng(1)
    u = rng.standard_normal((6, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    dev = []
    for r in (2e-3, 4e-3, 8e-3):
        d = periodic_greens3d(r * u, BOX, nu) - kelvin3d(r * u, nu)
        c = periodic_greens3d(1e-5 * u[:1], BOX, nu) - kelvin3d(1e-5 * u[:1], nu)
        dev.append(np.abs(d - c).max())
    assert dev[0] < 1e-6 * np.abs(kelvin3d(2e-3 * u, nu)).max()
    np.testing.assert_allclose(np.array(dev[1:]) / dev[:-1], 4.0, rtol=0.05)
    # the constant is O(1/W) and the same for every direction
    G = periodic_greens3d(1e-5 * u, BOX, nu) - kelvin3d(1e-5 * u, nu)
    np.testing.assert_allclose(G, np.broadcast_to(G[0], G.shape), atol=1e-8)


def test_against_smoothed_direct_fourier_sum():
    """Direct Fourier sum with a Gaussian filter of width s (no split, no erfc) against the
    Ewald function convolved with the same Gaussian (Gauss-Hermite, 7^3 nodes)."""
    nu, s = 0.2, 0.03
    x = np.array([[0.25, 0.1, -0.05], [0.0, 0.4, 0.3], [-0.45, 0.2, 0.1], [0.3, -0.3, 0.33]])
    F = fourier_greens3d(x, BOX, nu, smooth=s)
    z, w = np.polynomial.hermite_e.hermegauss(7)
    w = w / w.sum()
    g = np.stack(np.meshgrid(z, z, z, indexing="ij"), -1).reshape(-1, 3)
    wg = np.einsum("i,j,k->ijk", w, w, w).ravel()
    E = np.einsum("q,pqij->pij", wg, periodic_greens3d(x[:, None, :] + s * g[None], BOX, nu))
    np.testing.assert_allclose(F, E, rtol=0, atol=1e-9 * np.abs(E).max())
    # and the smoothing matters at this width (the test could fail)
    assert np.abs(F - periodic_greens3d(x, BOX, nu)).max() > 1e-5 * np.abs(E).max()


def test_navier_with_counter_force():
    """G lap u + G/(1-2 nu) grad div u = +F/V away from the source (the counter-force)."""
    nu, mu, h = 0.3, 2.0, 2e-3
    p = np.array([0.23, -0.17, 0.31])
    e = np.eye(3) * h
    pts = np.array([p + si * e[i] + sk * e[k] for i in range(3) for k in range(3)
                    for si in (1, -1) for sk in (1, -1)])
    Gp = periodic_greens3d(pts, BOX, nu, mu).reshape(3, 3, 2, 2, 3, 3)
    D = (Gp[:, :, 0, 0] - Gp[:, :, 0, 1] - Gp[:, :, 1, 0] + Gp[:, :, 1, 1]) / (4 * h * h)   # d_i d_k G
    lap = D[0, 0] + D[1, 1] + D[2, 2]
    graddiv = np.einsum("ikkj->ij", D)                # row i: d_i (d_k G_kj)
    lhs = mu * lap + mu / (1 - 2 * nu) * graddiv
    np.testing.assert_allclose(lhs, np.eye(3) / np.prod(BOX), atol=2e-3)


def test_zero_mean():
    n = 16
    g = (np.arange(n) + 0.5) / n - 0.5
    X = np.stack(np.meshgrid(g * BOX[0], g * BOX[1], g * BOX[2], indexing="ij"), -1).reshape(-1, 3)
    mean = periodic_greens3d(X, BOX, 0.3).mean(0)
    # midpoint rule on a 1/r singularity at a cell corner: error O(h^2)
    assert np.abs(mean).max() < 2 * (BOX.max() / n) ** 2 * np.abs(kelvin3d([0.1, 0, 0], 0.3)).max()


def test_kelvin3d_closed_form():
    nu, mu = 0.25, 1.5
    x = np.array([0.0, 0.0, 2.0])
    K = kelvin3d(x, nu, mu)
    pre = 1 / (16 * np.pi * mu * (1 - nu) * 2.0)
    np.testing.assert_allclose(K, pre * np.diag([3 - 4 * nu, 3 - 4 * nu, 4 - 4 * nu]), rtol=1e-15)


def test_bad_input():
    with pytest.raises(FemnetError, match="Poisson"):
        periodic_greens3d([0.1, 0.1, 0.1], BOX, 0.5)
    with pytest.raises(FemnetError, match="source"):
        periodic_greens3d([0.0, 0.0, 0.0], BOX, 0.3)
    with pytest.raises(FemnetError, match="source"):
        periodic_greens3d(BOX, BOX, 0.3)
    with pytest.raises(FemnetError, match="box"):
        periodic_greens3d([0.1, 0.1, 0.1], (1.0, -1.0, 1.0), 0.3)
    with pytest.raises(FemnetError, match="shape"):
        periodic_greens3d([0.1, 0.1], BOX, 0.3)
    with pytest.raises(FemnetError, match="shear"):
        kelvin3d([0.1, 0.1, 0.1], 0.3, mu=0.0)


def test_truncation_table_converges():
    from femnet.continuum.greens3d import truncation_table

    rows = truncation_table(tails=(4.0, 16.0, 36.0), radii=(0.1, 0.4), n_dir=3)
    err = [r["error"] for r in rows]
    assert err[0] > 1e-3 and err[1] < 1e-5 and err[2] < 1e-13
    assert rows[0]["n_k"] < rows[1]["n_k"] < rows[2]["n_k"]
