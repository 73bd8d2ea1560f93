"""Element matrices against the closed form; frames against beam theory."""

import numpy as np
import pytest

from femnet.frame import assemble, make_dofs, monopole_load
from femnet.frame.elements import (closed_form_bending, global_stiffness, local_stiffness,
                                   midpoint_local, reference_matrices, rotation)
from femnet.solvers import make_solver
from tests.conftest import frame_network


@pytest.mark.parametrize("l", [1e-3, 0.37, 2.0])
def test_reference_scaling_matches_closed_form(l):
    kappa, mu = 0.3, 7.0
    k = local_stiffness(np.array([l]), kappa, mu)[0]
    ib = [1, 2, 4, 5]
    np.testing.assert_allclose(k[np.ix_(ib, ib)], closed_form_bending(l, kappa), rtol=1e-12)
    np.testing.assert_allclose(k[np.ix_([0, 3], [0, 3])], mu / l * np.array([[1, -1], [-1, 1]]),
                               rtol=1e-12)
    kb, ka = reference_matrices()
    assert np.allclose(kb, closed_form_bending(1.0)) and np.allclose(ka, [[1, -1], [-1, 1]])
    # the production path (rank-one factors, rotated) against the textbook
    # frame element T^T k T with k assembled from the closed forms
    k6 = np.zeros((6, 6))
    k6[np.ix_(ib, ib)] = closed_form_bending(l, kappa)
    k6[np.ix_([0, 3], [0, 3])] = mu / l * np.array([[1, -1], [-1, 1]])
    phi = 0.7
    T = rotation(np.array([[np.cos(phi), np.sin(phi)]]))[0]
    K, _, _ = global_stiffness(l * np.array([[np.cos(phi), np.sin(phi)]]), kappa, mu)
    np.testing.assert_allclose(K[0], T.T @ k6 @ T, rtol=1e-12, atol=1e-12 * np.abs(k6).max())


def test_global_element_rigid_modes_and_symmetry():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(20, 2))
    K, _, l = global_stiffness(v, 0.1, 1.0)
    assert np.allclose(K, np.transpose(K, (0, 2, 1)))
    # translation and rotation about node a: zero energy
    for e in range(20):
        rot = np.array([0, 0, 1, -v[e, 1], v[e, 0], 1])
        for mode in (np.array([1, 0, 0, 1, 0, 0]), np.array([0, 1, 0, 0, 1, 0]), rot):
            assert np.abs(K[e] @ mode).max() < 1e-12 * np.abs(K[e]).max()
    assert np.all(np.linalg.eigvalsh(K).min(axis=1) > -1e-9)


def test_hermite_midpoint_is_exact_cubic():
    l = 0.7
    c = np.array([0.2, -0.5, 1.3, 0.9])          # w(s) = c0 + c1 s + c2 s^2 + c3 s^3
    w = lambda x: c[0] + c[1] * x + c[2] * x ** 2 + c[3] * x ** 3
    dw = lambda x: c[1] + 2 * c[2] * x + 3 * c[3] * x ** 2
    d = np.array([[0.1, w(0), dw(0), 0.3, w(l), dw(l)]])
    mid = midpoint_local(d, np.array([l]))[0]
    np.testing.assert_allclose(mid, [0.2, w(l / 2), dw(l / 2)], rtol=1e-13)


def test_rigid_body_modes_in_null_space(ref_net):
    from femnet.frame.nullspace import network_rigid_body_modes as rigid_body_modes
    dofs = make_dofs(ref_net, pinned=False)
    K = assemble(ref_net, dofs)
    B = rigid_body_modes(ref_net, dofs)
    scale = abs(K).max() * np.abs(B).max(axis=0)
    assert np.all(np.abs(K @ B).max(axis=0) < 1e-10 * scale)
    # and nothing else is soft: pinning the wall removes all three
    Kp = assemble(ref_net, make_dofs(ref_net))
    _, info = make_solver(Kp).solve(np.ones(Kp.shape[0]))
    assert info.min_eig > 1e-12


def _solve(net, loads, drop=()):
    dofs = make_dofs(net)
    K = assemble(net, dofs).toarray()
    keep = np.setdiff1d(np.arange(dofs.n_dof), drop)
    x = np.zeros(dofs.n_dof)
    x[keep] = np.linalg.solve(K[np.ix_(keep, keep)], loads(dofs)[keep])
    return dofs, x


def test_cantilever_tip_deflection_and_rotation():
    ell, kappa, mu, P = 1.3, 0.02, 5.0, 0.7
    n = 4
    pts = np.column_stack([np.linspace(0, ell, n + 1), np.zeros(n + 1)])
    net = frame_network(pts, [list(range(n + 1))], pinned=[0], kappa=kappa, mu=mu)

    def load(dofs):
        b = np.zeros(dofs.n_dof)
        b[dofs.trans[n, 1]] = P
        b[dofs.trans[n, 0]] = P
        return b
    # clamp: remove the root rotation (the wall itself only pins)
    dofs = make_dofs(net)
    root_rot = dofs.elem[0, 2]
    dofs, x = _solve(net, load, drop=[root_rot])
    tip_rot = dofs.elem[-1, 5]
    np.testing.assert_allclose(x[dofs.trans[n, 1]], P * ell ** 3 / (3 * kappa), rtol=1e-10)
    np.testing.assert_allclose(x[tip_rot], P * ell ** 2 / (2 * kappa), rtol=1e-10)
    np.testing.assert_allclose(x[dofs.trans[n, 0]], P * ell / mu, rtol=1e-10)


def test_simply_supported_beam_central_load():
    ell, kappa, mu, P = 2.0, 0.5, 3.0, 1.1
    pts = [[0, 0], [ell / 2, 0], [ell, 0]]
    net = frame_network(pts, [[0, 1, 2]], pinned=[0, 2], kappa=kappa, mu=mu, origin=1)
    dofs = make_dofs(net)
    for angle, expect in ((90, P * ell ** 3 / (48 * kappa)), (0, P * ell / (4 * mu))):
        ld = monopole_load(net, dofs, angle=angle, f=P)
        x, _ = make_solver(assemble(net, dofs)).solve(ld.rhs)
        np.testing.assert_allclose(np.hypot(*x[dofs.trans[1]]), expect, rtol=1e-10)


def test_hinged_two_bar_truss_carries_pure_axial_force():
    """Two filaments hinged at the apex, pinned at the supports: a statically
    determinate truss, so the members are bending free and the apex moves
    ``P l / (2 mu cos^2 a)`` under a vertical load."""
    a, ell, kappa, mu, P = np.deg2rad(35), 1.7, 0.3, 2.0, 0.4
    apex = [0, 0]
    pts = [[-ell * np.sin(a), -ell * np.cos(a)], [ell * np.sin(a), -ell * np.cos(a)], apex]
    net = frame_network(pts, [[0, 2], [1, 2]], pinned=[0, 1], kappa=kappa, mu=mu, origin=2)
    dofs = make_dofs(net)
    assert dofs.n_rot == 4  # each filament keeps its own rotation at the hinge
    rhs = np.zeros(dofs.n_dof)
    rhs[dofs.trans[2, 1]] = P
    x, _ = make_solver(assemble(net, dofs)).solve(rhs)
    np.testing.assert_allclose(x[dofs.trans[2, 1]], P * ell / (2 * mu * np.cos(a) ** 2), rtol=1e-10)
    assert abs(x[dofs.trans[2, 0]]) < 1e-12
    from femnet.frame.energy import segment_energies
    st, be, _ = segment_energies(net, dofs, x)
    assert be.max() < 1e-14 * st.max()
