"""Periodic continuum Green's function: Ewald split, Navier, Kelvin limit, and an
independent scikit-fem periodic P2 model."""

import numpy as np
import pytest

from femnet.continuum.greens import lame_lambda
from femnet.continuum.periodic import kelvin, periodic_g_modes, periodic_greens
from femnet.errors import FemnetError

BOX = (1.0, 0.8)


@pytest.fixture(scope="module")
def pts():
    return np.random.default_rng(0).uniform(-0.5, 0.5, (300, 2)) * BOX


@pytest.mark.parametrize("nu", [1 / 3, -0.4, 0.8])
def test_independent_of_ewald_split(pts, nu):
    G = periodic_greens(pts, BOX, nu)
    for a in (0.05, 0.2):
        np.testing.assert_allclose(periodic_greens(pts, BOX, nu, split=a), G, rtol=0, atol=1e-13)


def test_periodic_and_symmetric(pts):
    G = periodic_greens(pts, BOX, 0.3)
    np.testing.assert_allclose(periodic_greens(pts + [3.0, -1.6], BOX, 0.3), G, atol=1e-14)
    np.testing.assert_allclose(periodic_greens(-pts, BOX, 0.3), G, atol=1e-14)   # G(-x) = G(x)
    np.testing.assert_allclose(G, np.swapaxes(G, -1, -2), atol=1e-15)           # reciprocity


def test_navier_with_counter_force():
    """mu lap u + (mu + lam) grad div u = +F/A away from the source (the counter-force)."""
    nu, mu, h = 0.3, 2.0, 1e-3
    lam = lame_lambda(mu, nu)
    p = np.array([0.23, -0.17])
    e = np.eye(2) * h
    D = {(i, k): (periodic_greens(p + e[i] + e[k], BOX, nu, mu) - periodic_greens(p + e[i] - e[k], BOX, nu, mu)
                  - periodic_greens(p - e[i] + e[k], BOX, nu, mu) + periodic_greens(p - e[i] - e[k], BOX, nu, mu))
         / (4 * h * h) for i in range(2) for k in range(2)}
    lap = D[0, 0] + D[1, 1]
    graddiv = np.array([D[i, 0][0] + D[i, 1][1] for i in range(2)])
    np.testing.assert_allclose(mu * lap + (mu + lam) * graddiv, np.eye(2) / (BOX[0] * BOX[1]),
                               atol=2e-3)


def test_kelvin_near_field_and_zero_mean():
    nu = 0.3
    xs = np.array([[1e-4, 0], [0, 2e-4], [7e-5, -7e-5]])
    d = periodic_greens(xs, BOX, nu) - kelvin(xs, nu)
    np.testing.assert_allclose(d, np.broadcast_to(d[0], d.shape), atol=1e-6)        # G = Kelvin + constant near the source
    n = 300
    g = (np.arange(n) + 0.5) / n - 0.5
    X = np.stack(np.meshgrid(g * BOX[0], g * BOX[1] + 1e-3, indexing="ij"), -1).reshape(-1, 2)
    mean = periodic_greens(X, BOX, nu).mean(0)
    assert np.abs(mean).max() < 1e-3 * np.abs(kelvin(np.array([0.1, 0.0]), nu)).max()


def test_bad_input():
    with pytest.raises(FemnetError):
        periodic_greens([0.1, 0.1], BOX, 1.2)
    with pytest.raises(FemnetError):
        periodic_greens([0.0, 0.0], BOX, 0.3)
    with pytest.raises(FemnetError):
        periodic_greens([0.1, 0.1], (1.0, -1.0), 0.3)


def _fem_periodic(box, nu, mu, n):
    """P2 scikit-fem solution: unit force along x at the origin node, counter-force
    -F/A as a body force, periodic by identifying dofs, zero mean displacement."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve
    from skfem import Basis, BilinearForm, ElementTriP2, LinearForm, MeshTri

    lam = lame_lambda(mu, nu)
    m = MeshTri.init_tensor(np.linspace(0, box[0], n + 1), np.linspace(0, box[1], int(round(n * box[1] / box[0])) + 1))
    basis = Basis(m, ElementTriP2())

    def form(c):
        @BilinearForm
        def f(u, v, w):
            gu, gv = u.grad, v.grad
            return sum(c[i][j] * gu[j] * gv[i] for i in range(2) for j in range(2))
        return f.assemble(basis)
    # stiffness blocks for (test component, trial component)
    Kxx = form([[2 * mu + lam, 0], [0, mu]])
    Kyy = form([[mu, 0], [0, 2 * mu + lam]])
    Kxy = form([[0, lam], [mu, 0]])          # test x, trial y: lam v_x,x u_y,y + mu v_x,y u_y,x
    K = sp.bmat([[Kxx, Kxy], [Kxy.T, Kyy]]).tocsr()
    ones = LinearForm(lambda v, w: v).assemble(basis)
    # periodic identification of dof locations
    loc = basis.doflocs.T % box
    loc[np.isclose(loc, box, atol=1e-9)] = 0.0
    key = np.round(loc / (box / (4 * n))).astype(np.int64)
    _, per = np.unique(key[:, 0] * 10 ** 6 + key[:, 1], return_inverse=True)
    nd, npr = basis.N, per.max() + 1
    P1 = sp.csr_matrix((np.ones(nd), (np.arange(nd), per)), shape=(nd, npr))
    P = sp.block_diag([P1, P1]).tocsr()
    area = box[0] * box[1]
    f = np.zeros(2 * nd)
    src = int(np.argmin(np.sum(basis.doflocs.T ** 2, axis=1)))
    f[src] += 1.0
    f[:nd] -= ones / area
    Kp, fp = (P.T @ K @ P).tocsr(), P.T @ f
    keep = np.ones(2 * npr, bool)
    keep[[per[src], npr + per[src]]] = False      # pin the source's translations
    up = np.zeros(2 * npr)
    up[keep] = spsolve(Kp[keep][:, keep].tocsc(), fp[keep])
    u = P @ up
    u[:nd] -= ones @ u[:nd] / area
    u[nd:] -= ones @ u[nd:] / area
    return basis, u[:nd], u[nd:]


@pytest.mark.parametrize("box,nu", [((1.0, 1.0), 1 / 3), ((1.0, 0.75), -0.3)])
def test_against_scikit_fem_periodic_model(box, nu):
    mu = 1.5
    basis, ux, uy = _fem_periodic(np.array(box), nu, mu, 40)
    rng = np.random.default_rng(1)
    q = rng.uniform(0, 1, (200, 2)) * box
    dq = q - box * np.round(q / box)
    far = np.hypot(*dq.T) > 0.2 * min(box)
    q, dq = q[far], dq[far]
    probe = basis.probes(q.T)
    fem = np.column_stack([probe @ ux, probe @ uy])
    G = periodic_greens(dq, box, nu, mu)[:, :, 0]
    scale = np.abs(G).max()
    assert np.abs(fem - G).max() < 2e-3 * scale


def test_modes_approach_kelvin_in_a_large_box():
    """In a box much larger than r the orientation-averaged modes are the Kelvin
    ones: g_r_0 = (lam + mu) / (4 pi mu (lam + 2 mu)), anisotropic modes ~ 0."""
    nu, mu = 1 / 3, 1.0
    lam = lame_lambda(mu, nu)
    m = periodic_g_modes(np.array([0.2, 0.4]), 40.0, nu, mu, nt=32, n_orient=8)
    np.testing.assert_allclose(m["g_r_0"], (lam + mu) / (4 * np.pi * mu * (lam + 2 * mu)), rtol=1e-3)
    assert np.abs(m["g_f_2"]).max() < 1e-4 and np.abs(m["g_n_0"]).max() < 1e-4
    np.testing.assert_allclose(m["g_f_0"][1] - m["g_f_0"][0],
                               -(lam + 3 * mu) / (4 * np.pi * mu * (lam + 2 * mu)) * np.log(2), rtol=1e-3)


def test_energy_density_is_kelvins_in_a_large_box():
    """2 pi r^2 e(r) = (lam + 3 mu) / (8 pi mu (lam + 2 mu)): half the work of the
    Kelvin field between two rings, per log r."""
    from femnet.continuum.periodic import periodic_energy_density
    nu, mu = 0.35, 1.7
    lam = lame_lambda(mu, nu)
    r = np.array([0.1, 0.3])
    e = periodic_energy_density(r, 200.0, nu, mu, nt=16, n_orient=4)
    np.testing.assert_allclose(2 * np.pi * r ** 2 * e, (lam + 3 * mu) / (8 * np.pi * mu * (lam + 2 * mu)),
                               rtol=1e-4)
    small = periodic_energy_density(np.array([1.5]), 6.0, nu, mu, nt=16, n_orient=4)
    big = periodic_energy_density(np.array([1.5]), 200.0, nu, mu, nt=16, n_orient=4)
    assert abs(small[0] / big[0] - 1) > 0.05                 # the images matter at W/4 of a small box
