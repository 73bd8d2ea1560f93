"""Corotational frames and the Newton path solver against exact results."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.special import ellipkinc, ellipk

from femnet.errors import FemnetError, FloppyNetworkError
from femnet.frame.response import compile_model, solve
from femnet.network import make_disc_network
from femnet.nonlinear.corotational import Frame
from femnet.nonlinear.newton import NewtonOptions
from femnet.nonlinear.path import solve_path
from femnet.nonlinear.solve import solve_nonlinear


def chain(n=40, L=1.0, mu=1e6, kappa=1.0, clamp=True, pin_end_y=False):
    """Straight chain of ``n`` segments along x; node 0 clamped (or pinned).

    Returns ``(vectors, edofs, n_dof, node_dofs (n+1, 3))``; one rotation per
    node (a continuous, welded beam)."""
    nd = np.full((n + 1, 3), -1)
    free = np.ones((n + 1, 3), bool)
    free[0, :2] = False
    if clamp:
        free[0, 2] = False
    if pin_end_y:
        free[n, 1] = False
    nd[free] = np.arange(free.sum())
    v = np.tile([L / n, 0.0], (n, 1))
    return v, np.column_stack([nd[:-1], nd[1:]]), int(free.sum()), nd


def elastica_tip(a):
    """Tip ``(ux, uy, theta)`` of a clamped inextensible elastica (L = kappa = 1)
    under a dead transverse end load ``P = a``: shooting on ``theta'' = -a cos(theta)``."""
    def rhs(s, y):
        return [y[1], -a * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])]

    def end(c):
        return solve_ivp(rhs, (0, 1), [0, c, 0, 0], rtol=1e-12, atol=1e-12).y[:, -1]
    c = brentq(lambda c: end(c)[1], 0, a)
    th, _, x, y = end(c)
    return x - 1, y, th


def test_element_force_is_energy_gradient_and_tangent_its_jacobian():
    rng = np.random.default_rng(3)
    e = 4
    v = rng.standard_normal((e, 2))
    fr = Frame(v, np.arange(6 * e).reshape(e, 6), rng.uniform(0.5, 2, e), rng.uniform(0.01, 0.1, e), 6 * e,
               spring_dofs=[[2, 5], [8, -1]], spring_k=[0.3, 0.7])
    assert_gradient_and_jacobian(fr, 0.4 * rng.standard_normal(6 * e), 1e-6, 1e-8)


def assert_gradient_and_jacobian(fr, x, h, jac_tol):
    """The residual at ``x`` is the energy's central-difference gradient (1e-8), the tangent
    its Jacobian (``jac_tol``) and symmetric; the material diagonal Newton regularises
    with is read off the full or clipped tangent alike."""
    R, st = fr.residual(x, 0.0)
    K = fr.tangent(st).csr().toarray()
    I = np.eye(fr.n_dof)
    grad = np.array([(fr.energy(x + h * u, 0)[0] - fr.energy(x - h * u, 0)[0]) / (2 * h) for u in I])
    jac = np.array([(fr.residual(x + h * u, 0)[0] - fr.residual(x - h * u, 0)[0]) / (2 * h) for u in I]).T
    assert np.abs(grad - R).max() < 1e-8 * np.abs(R).max()
    assert np.abs(jac - K).max() < jac_tol * np.abs(K).max()
    assert np.abs(K - K.T).max() < 1e-14 * np.abs(K).max()
    for clip in (False, True):
        np.testing.assert_array_equal(fr.material_diagonal(fr.tangent(st, clip=clip)),
                                      fr.tangent(st, material_only=True).diagonal())


def test_rigid_rotation_of_loaded_state_adds_no_energy():
    rng = np.random.default_rng(5)
    net = make_disc_network(12, R=1.0, seed=2, lam=0.2)
    model = compile_model(net, pinned=False)
    dofs = model.dofs
    fr = Frame.from_model(model)
    x = 0.02 * rng.standard_normal(dofs.n_dof)
    E0, st0 = fr.energy(x, 0.0)
    f0 = fr.element_forces(st0)
    phi = 1.1
    c, s = np.cos(phi), np.sin(phi)
    Q = np.array([[c, -s], [s, c]])
    u = np.where(dofs.trans >= 0, x[np.maximum(dofs.trans, 0)], 0.0)
    moved = (net.points + u) @ Q.T - net.points          # rotate the deformed positions
    y = x.copy()
    y[dofs.trans] = moved
    y[dofs.n_trans:] += phi
    E1, st1 = fr.energy(y, 0.0)
    assert E0 > 0
    assert abs(E1 - E0) < 1e-11 * E0
    f1 = fr.element_forces(st1)
    rot = np.concatenate([f0[:, 0:2] @ Q.T, f0[:, 2:3], f0[:, 3:5] @ Q.T, f0[:, 5:6]], axis=1)
    assert np.abs(f1 - rot).max() < 1e-9 * np.abs(f0).max()


def test_small_strain_limit_is_the_linear_frame():
    net = make_disc_network(29.1, R=1.0, seed=0, lam=0.191)
    model = compile_model(net)
    dofs, K = model.dofs, model.system
    fr = Frame.from_model(model)
    st = fr.state(np.zeros(dofs.n_dof), 0.0)
    Kt = fr.tangent(st)
    assert np.abs(Kt.Ke - K.Ke).max() < 1e-12 * np.abs(K.Ke).max()
    (lin,) = solve(net, [("monopole", {"angle": 90})])
    # this soft network moves 38 L under a unit force: nonlinear corrections are
    # O(eps * 38) relative; they vanish linearly and reach 1e-8 well before rounding
    errs = []
    for eps in (1e-9, 1e-11):
        frl = Frame.from_model(model, f=eps * lin.load.rhs)
        res = solve_path(frl, [1.0], NewtonOptions(tol_force=1e-12))
        errs.append(np.linalg.norm(res.x / eps - lin.x) / np.linalg.norm(lin.x))
    assert errs[1] < 1e-8
    assert 50 < errs[0] / errs[1] < 200
    # stored energy is the linear 1/2 f.u
    assert abs(res.path["path_energy"][0] / eps ** 2 - lin.energy) < 1e-8 * lin.energy


@pytest.mark.parametrize("a", [1.0, 3.0, 10.0])
def test_elastica_cantilever_under_dead_end_load(a):
    v, ed, n_dof, nd = chain()
    f = np.zeros(n_dof)
    f[nd[-1, 1]] = a
    fr = Frame(v, ed, 1e6, 1.0, n_dof, f=f)
    res = solve_path(fr, np.arange(1, 11) / 10)
    ux, uy, th = res.x[nd[-1]]
    ex = elastica_tip(a)
    assert abs(ux - ex[0]) < 1e-3 and abs(uy - ex[1]) < 1e-3 and abs(th - ex[2]) < 1e-3
    # the tip angle of the shooting solution against the closed form
    # sqrt(a) = K(k) - F(phi1, k), k = sin(pi/4 + th/2), sin(phi1) = 1/(sqrt(2) k)
    k = np.sin(np.pi / 4 + ex[2] / 2)
    m = k * k
    assert abs(ellipk(m) - ellipkinc(np.arcsin(1 / (np.sqrt(2) * k)), m) - np.sqrt(a)) < 1e-8
    # every step converged to the stated tolerance
    assert np.all(res.path["path_residual"] <= 1e-8)


def test_work_of_dead_load_equals_stored_energy():
    v, ed, n_dof, nd = chain(n=20)
    f = np.zeros(n_dof)
    f[nd[-1, 1]] = 5.0
    fr = Frame(v, ed, 1e5, 1.0, n_dof, f=f)
    lams = np.linspace(0, 1, 201)[1:]
    tips = []
    res = solve_path(fr, lams, callback=lambda k, x, *a: tips.append(x[nd[-1, 1]]))
    uy = np.concatenate([[0.0], tips])
    work = 5.0 * np.trapezoid(np.concatenate([[0.0], lams]), uy)
    assert abs(work - res.path["path_energy"][-1]) < 1e-4 * res.path["path_energy"][-1]


def test_rotational_spring_rigid_bar_exact():
    """Stiff bar (mu = kappa = 1e6) hinged at a fixed point through a spring k under a
    dead transverse end load P: k theta = P L cos(theta)."""
    k, P = 1.0, 2.0
    fr = Frame([[1.0, 0.0]], [[-1, -1, 0, 1, 2, 3]], 1e6, 1e6, 4, f=[0, 0, P, 0],
               spring_dofs=[[0, -1]], spring_k=[k])
    res = solve_path(fr, np.arange(1, 11) / 10)
    th = brentq(lambda t: k * t - P * np.cos(t), 0, np.pi / 2)
    # the bar's own compliance (1/1e6) is the only error
    assert abs(res.x[1] - (np.cos(th) - 1)) < 1e-5 and abs(res.x[2] - np.sin(th)) < 1e-5
    assert abs(res.x[0] - th) < 1e-5


def test_euler_buckling_load_of_pinned_column_is_reported():
    """A perfect column (40 elements) loaded to 1.5 P_E: the stability tracking locates
    the bifurcation within 1 % of the Euler load of the axially compliant column and
    follows the stable branch (along the critical mode, the elastica's end shortening);
    ``on_indefinite="raise"`` stops at it with the bracket instead."""
    v, ed, n_dof, nd = chain(n=40, mu=1e4, clamp=False, pin_end_y=True)
    f = np.zeros(n_dof)
    f[nd[-1, 0]] = -1.5 * np.pi ** 2         # 1.5 x the Euler load pi^2 kappa / L^2
    fr = Frame(v, ed, 1e4, 1.0, n_dof, f=f)
    res = solve_path(fr, np.arange(1, 11) / 10)
    (ev,) = res.events
    # first instability of the axially compliant column: P_cr = pi^2 kappa / l^2 with
    # the shortened length (1 - P/mu), within 1 %
    assert ev.kind == "bifurcation" and abs(ev.load * 1.5 - 1.0) < 0.01 and "stable branch" in ev.action
    assert abs(-res.x[nd[-1, 0]] - 0.636412) < 2e-3 and res.stable
    with pytest.raises(FloppyNetworkError) as info:
        solve_path(fr, np.arange(1, 11) / 10, NewtonOptions(max_cuts=12, on_indefinite="raise"))
    lam_cr = 0.5 * (info.value.load_factor + info.value.load_factor_failed) * 1.5
    assert abs(lam_cr - 1.0) < 0.01
    assert "limit or bifurcation" in str(info.value)


def test_solve_nonlinear_keys_and_equilibrium_of_reactions():
    v, ed, n_dof, nd = chain(n=20)
    f = np.zeros(n_dof)
    f[nd[-1, 1]] = 3.0
    f[nd[-1, 0]] = 1.0
    fr = Frame(v, ed, 1e5, 1.0, n_dof, f=f)
    nodes = np.column_stack([np.arange(20), np.arange(1, 21)])
    out = solve_nonlinear(fr, nodes, nd[:, :2], steps=5)
    for key in ("displacement", "rotation", "axial_force", "shear_force", "moment", "stretch_energy",
                "bend_energy", "reaction", "path_load", "path_energy", "path_iterations"):
        assert key in out
    assert out["displacement"].shape == (21, 2) and out["moment"].shape == (20, 2)
    assert np.allclose(out["reaction"][0], [-1.0, -3.0], atol=1e-6)
    assert np.all(out["reaction"][1:] == 0)
    np.testing.assert_allclose(out["path_load"], np.arange(1, 6) / 5)
    assert np.all(np.diff(out["path_energy"]) > 0)
    # clamp moment balances the dead load about the support
    tip = np.array([1.0, 0.0]) + out["displacement"][-1]
    assert abs(out["moment"][0, 0] + (tip[0] * 3.0 - tip[1] * 1.0)) < 1e-6 * 3


def test_bad_input_is_a_femnet_error():
    with pytest.raises(FemnetError):
        Frame([[0.0, 0.0]], [[0, 1, 2, 3, 4, 5]], 1, 1, 6)
    with pytest.raises(FemnetError):
        Frame([[1.0, 0.0]], [[0, 1, 2, 3, 4, 9]], 1, 1, 6)
    fr = Frame([[1.0, 0.0]], [[-1, -1, -1, 0, 1, 2]], 1, 1, 3, f=[0, 1, 0])
    with pytest.raises(FemnetError):
        solve_path(fr, [0.5, 0.2])


def _translated_cantilever(T, n=10):
    """Cantilever (mu = 1e3, kappa = 1) under a transverse tip load 1 whose clamp is
    moved rigidly by ``(T, T)``: the same elastic problem for every ``T``, but the
    chord increments are differences of values of size ``T``, so the residual of
    the exact equilibrium rounds to ~``eps T mu / l0`` (the rounding floor)."""
    v, ed, n_dof, nd = chain(n, mu=1e3)
    d0 = np.zeros((n, 6))
    d0[0, :2] = T
    f = np.zeros(n_dof)
    f[nd[n, 1]] = 1.0
    x0 = np.zeros(n_dof)
    x0[nd[1:, :2].ravel()] = T                 # start from the rigid translation
    return Frame(v, ed, 1e3, 1.0, n_dof, d0=d0, f=f), x0, nd


#: the minimisation mode of the shear curves (the start x0 is no equilibrium at lam = 0,
#: which the load-control jump check of the raise mode would reject)
SHIFT = dict(on_indefinite="shift")


def test_residual_stalled_at_its_rounding_floor_is_accepted_and_stated():
    fr0, x00, nd = _translated_cantilever(0.0)
    ref = solve_path(fr0, [1.0], NewtonOptions(**SHIFT), x0=x00)
    assert ref.path["path_at_floor"][0] == 0 and ref.path["path_residual"][0] <= 1e-8
    fr, x0, _ = _translated_cantilever(1e6)
    with pytest.raises(FemnetError):            # strict: the floor (~1e-6) is above 1e-8
        solve_path(fr, [1.0], NewtonOptions(accept_floor=False, max_cuts=2, **SHIFT), x0=x0)
    res = solve_path(fr, [1.0], NewtonOptions(**SHIFT), x0=x0)
    p = res.path
    assert p["path_at_floor"][0] >= 1
    assert 1e-8 < p["path_residual"][0] <= p["path_residual_floor"][0]
    assert "rounding floor" in res.summary()
    # translation invariance: the same deflection as without the rigid motion,
    # to the floor's accuracy (rounding of T = 1e6 is 2e-10)
    tip = res.x[nd[-1]] - [1e6, 1e6, 0.0]
    np.testing.assert_allclose(tip, ref.x[nd[-1]], atol=1e-7)


def test_unconverged_residual_above_the_floor_still_fails(monkeypatch):
    # stopped by the iteration limit (4 iterations: the minimisation's budget is not
    # extended here, though it would still converge: MAX_EXTEND, tests/test_shear.py)
    import femnet.nonlinear.newton as nm
    monkeypatch.setattr(nm, "MAX_EXTEND", 1)
    fr, x0, _ = _translated_cantilever(1e6)
    with pytest.raises(FemnetError, match="did not converge"):
        solve_path(fr, [1.0], NewtonOptions(max_iter=1, max_cuts=0, **SHIFT), x0=x0)


def test_end_rotations_beyond_pi_of_a_buckled_segment_are_continuous():
    """A C-shaped segment (end rotations of opposite sign) whose end passes |t| = pi
    relative to the chord: the energy is the closed form kappa/(2 l0) (4 ta^2 + 4 ta tb
    + 4 tb^2) + mu l0 beta^2 / 2 (the bow's arc length on the fixed chord) with the
    unwrapped rotations, so it has no jump at pi."""
    kappa = 0.7
    fr = Frame([[1.0, 0.0]], [[-1, -1, 0, -1, -1, 1]], 1.0, kappa, 2)
    for ta, tb in ((np.pi - 1e-3, -3.0), (np.pi + 1e-3, -3.0), (3.3, -2.9), (-3.3, 2.9)):
        E, st = fr.energy(np.array([ta, tb]), 0.0)
        beta = (2 * ta ** 2 - ta * tb + 2 * tb ** 2) / 30
        assert abs(E - kappa / 2 * (4 * ta ** 2 + 4 * ta * tb + 4 * tb ** 2) - beta ** 2 / 2) < 1e-12
        assert abs(st.ta - ta) < 1e-15 and abs(st.tb - tb) < 1e-15
