"""The 3D frame element, dof map and assembly against closed forms.

Every check here can fail: the cantilever and the element against textbook
formulas, null spaces by counting eigenvalues, invariance under rotation and
the planar limit against the 2D element.
"""

from dataclasses import dataclass

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from femnet.errors import FemnetError, FloppyNetworkError
from femnet.frame.assembly import element_system
from femnet.frame.dofs import HINGED, SPRING, WELDED, make_dofs
from femnet.frame.elements import (KAPPA_T_RATIO, TERMS, element_factors, factors_to_blocks,
                                   rotation)
from femnet.frame.energy import element_displacements
from femnet.frame.forces import element_end_forces
from femnet.frame.nullspace import (fix_dofs, network_rigid_body_modes, remove_spins, spin_fibres,
                                    spin_modes)
from femnet.network.model import SegmentGeometry
from femnet.problem.model import Problem
from femnet.solvers import make_solver


@dataclass
class Model3(SegmentGeometry):
    """The least a 3D frame model carries (the layout of :mod:`femnet.frame.dofs`)."""

    points: np.ndarray
    segments: np.ndarray
    filament: np.ndarray
    fix: np.ndarray
    joint: np.ndarray
    k_theta: np.ndarray
    mu: object = 1.0
    kappa: object = 1.0
    kappa_t: object = None
    shift: np.ndarray | None = None
    box: np.ndarray | None = None


def model(points, chains, joint=None, k_theta=0.0, **kw):
    points = np.asarray(points, float)
    seg = np.array([(a, b) for c in chains for a, b in zip(c[:-1], c[1:])])
    fil = np.concatenate([np.full(len(c) - 1, f) for f, c in enumerate(chains)])
    n = len(points)
    joint = np.zeros(n, np.int8) if joint is None else np.asarray(joint, np.int8)
    return Model3(points, seg, fil, np.zeros((n, points.shape[1] + 1), bool), joint,
                  np.full(n, float(k_theta)), **kw)


def dense_K(m, dofs=None):
    dofs = make_dofs(m) if dofs is None else dofs
    return element_system(m, dofs).csr().toarray(), dofs


def nullity(K):
    w = np.linalg.eigvalsh(K)
    return int(np.sum(w < 1e-10 * w.max()))


def random_rotation(seed):
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def textbook_local(l, mu, kappa, kappa_t):
    """12 x 12 local stiffness of the 3D frame element (e.g. Przemieniecki),
    dofs ``(u, v, w, rx, ry, rz)`` per end, x along the member."""
    k = np.zeros((12, 12))
    a, g, b = mu / l, kappa_t / l, kappa / l ** 3

    def put(i, j, v):
        k[i, j] = k[j, i] = v
    for i, j, v in ((0, 0, a), (6, 6, a), (0, 6, -a), (3, 3, g), (9, 9, g), (3, 9, -g)):
        put(i, j, v)
    # v - rz plane (rz = dv/dx), w - ry plane (ry = -dw/dx)
    for (d1, r1, d2, r2), s in (((1, 5, 7, 11), 1.0), ((2, 4, 8, 10), -1.0)):
        put(d1, d1, 12 * b), put(d2, d2, 12 * b), put(d1, d2, -12 * b)
        put(r1, r1, 4 * b * l * l), put(r2, r2, 4 * b * l * l), put(r1, r2, 2 * b * l * l)
        put(d1, r1, s * 6 * b * l), put(d1, r2, s * 6 * b * l)
        put(d2, r1, -s * 6 * b * l), put(d2, r2, -s * 6 * b * l)
    return k


def test_element_against_textbook_and_frame_independent():
    rng = np.random.default_rng(1)
    v = rng.normal(size=(6, 3)) * [[1], [1e-3], [1], [10], [1], [1]]
    v[1] = [0, 0, 0.3]                                     # along an axis
    mu, kappa, kappa_t = 3.0, 0.02, rng.uniform(0.005, 0.05, 6)
    F, k, t, l = element_factors(v, kappa, mu, kappa_t)
    K = factors_to_blocks(F, k)
    assert F.shape == (6, 6, 12) and k.shape == (6, 6)
    for e in range(6):
        T = rotation(t[e:e + 1], normals=rng.normal(size=(1, 3)))[0]   # any perpendicular pair
        assert np.allclose(T @ T.T, np.eye(12), atol=1e-14)
        ref = T.T @ textbook_local(l[e], mu, kappa, kappa_t[e]) @ T
        np.testing.assert_allclose(K[e], ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    # another perpendicular pair: other factors, the same element matrices
    F2, k2, _, _ = element_factors(v, kappa, mu, kappa_t, normals=rng.normal(size=(6, 3)))
    assert np.abs(F2 - F).max() > 0.1
    np.testing.assert_allclose(factors_to_blocks(F2, k2), K, rtol=0, atol=1e-13 * np.abs(K).max())
    # default torsion modulus
    F3, k3, _, _ = element_factors(v, kappa, mu)
    np.testing.assert_allclose(k3[:, TERMS[3]["twist"]][:, 0] * l, 2 * kappa * KAPPA_T_RATIO)


def cantilever(direction, n, ell, mu, kappa, kappa_t):
    t = np.asarray(direction, float) / np.linalg.norm(direction)
    pts = np.linspace(0, ell, n + 1)[:, None] * t + [0.3, -0.2, 0.1]
    m = model(pts, [list(range(n + 1))], mu=mu, kappa=kappa, kappa_t=kappa_t)
    m.fix[0] = True                                          # clamped root
    return m, t


@pytest.mark.parametrize("n", [1, 5])
def test_cantilever_tip_force_and_moment(n):
    ell, mu, kappa, kappa_t = 1.7, 5.0, 0.03, 0.011
    m, t = cantilever([0.3, -0.8, 0.52], n, ell, mu, kappa, kappa_t)
    dofs = make_dofs(m)
    assert dofs.dim == 3 and dofs.n_rot_comp == 3 and dofs.elem.shape == (n, 12)
    assert dofs.n_dof == 6 * n
    P, M = np.array([0.4, 0.7, -0.3]), np.array([-0.05, 0.02, 0.09])
    f = np.zeros(dofs.n_dof)
    f[dofs.trans[n]] = P
    f[dofs.elem[-1, dofs.rotation_columns(1)]] = M
    x = spla.spsolve(element_system(m, dofs).csr().tocsc(), f)
    u, th = x[dofs.trans[n]], x[dofs.elem[-1, dofs.rotation_columns(1)]]
    Pp, Mp = P - (P @ t) * t, M - (M @ t) * t
    u_ref = ((P @ t) * ell / mu * t + Pp * ell ** 3 / (3 * kappa)
             + np.cross(Mp, t) * ell ** 2 / (2 * kappa))
    th_ref = (np.cross(t, Pp) * ell ** 2 / (2 * kappa) + Mp * ell / kappa
              + (M @ t) * ell / kappa_t * t)
    np.testing.assert_allclose(u, u_ref, rtol=1e-10, atol=1e-10 * np.abs(u_ref).max())
    np.testing.assert_allclose(th, th_ref, rtol=1e-10, atol=1e-10 * np.abs(th_ref).max())
    # the terms: stretching, bending, twisting energy as in beam theory
    S = element_system(m, dofs)
    p = np.einsum("eri,ei->er", S.F, element_displacements(S.edofs, x)) ** 2 * 0.5 * S.k
    twist = p[:, TERMS[3]["twist"]].sum()
    np.testing.assert_allclose(twist, 0.5 * (M @ t) ** 2 * ell / kappa_t, rtol=1e-10)
    np.testing.assert_allclose(p[:, TERMS[3]["stretch"]].sum(), 0.5 * (P @ t) ** 2 * ell / mu,
                               rtol=1e-10)
    np.testing.assert_allclose(p.sum(), 0.5 * f @ x, rtol=1e-12)
    # end forces K_e d_e (the generic member-force product): the tip carries
    # the load, every segment is in equilibrium (forces and moments)
    fg = element_end_forces(S, element_displacements(S.edofs, x))
    np.testing.assert_allclose(fg[-1, 6:9], P, rtol=1e-10)
    np.testing.assert_allclose(fg[-1, 9:12], M, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(fg[:, 0:3] + fg[:, 6:9], 0, atol=1e-12)
    v = m.segment_vectors()
    np.testing.assert_allclose(fg[:, 3:6] + fg[:, 9:12] + np.cross(v, fg[:, 6:9]), 0, atol=1e-12)
    axial = np.einsum("ei,ei->e", fg[:, 6:9], v) / np.linalg.norm(v, axis=1)
    np.testing.assert_allclose(axial, P @ t, rtol=1e-10)


def tetrahedron(bent=False, joint=None, k_theta=0.0, short=None):
    """Six fibres along the edges of a tetrahedron, each through a midpoint
    node (``bent``: fibre 0's midpoint off its line; ``short``: fibre 0 gets
    a segment of that length after it), ball-jointed at the four vertices."""
    V = np.array([[0, 0, 0], [1.1, 0.1, 0], [0.4, 0.9, 0.1], [0.3, 0.35, 0.8]])
    edges = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    mids = np.array([V[a] + 0.43 * (V[b] - V[a]) for a, b in edges])
    if bent:
        mids[0] += [0, 0.05, 0.02]
    pts = np.vstack([V, mids])
    chains = [[a, 4 + i, b] for i, (a, b) in enumerate(edges)]
    if short is not None:
        pts = np.vstack([pts, mids[0] + short * (V[1] - V[0]) / np.linalg.norm(V[1] - V[0])])
        chains[0] = [0, 4, 10, 1]
        joint = None if joint is None else np.r_[joint, HINGED]
    return model(pts, chains, joint=joint, k_theta=k_theta, mu=2.0, kappa=0.01, kappa_t=0.004)


def test_rigid_body_modes_and_spins_are_the_null_space():
    m = tetrahedron()
    K, dofs = dense_K(m)
    B = network_rigid_body_modes(m, dofs)
    assert B.shape == (dofs.n_dof, 6)
    assert np.abs(K @ B).max() < 1e-12 * np.abs(K).max() * np.abs(B).max()
    fibres, _ = spin_fibres(m, dofs)
    np.testing.assert_array_equal(fibres, np.arange(6))
    S = spin_modes(m, dofs, fibres).toarray()
    assert np.abs(K @ S).max() < 1e-13 * np.abs(K).max()
    assert np.linalg.matrix_rank(np.column_stack([B, S])) == 12
    assert nullity(K) == 6 + 6
    reduced, spins = remove_spins(m, dofs)
    assert reduced.n_dof == dofs.n_dof - 6 and reduced.n_rot == dofs.n_rot - 6
    np.testing.assert_array_equal(spins, fibres)
    assert nullity(dense_K(m, reduced)[0]) == 6
    # welded, spring and clamped vertices take the spin of the fibres through them
    joint = np.zeros(10, np.int8)
    joint[3], joint[2] = WELDED, SPRING
    m = tetrahedron(joint=joint, k_theta=0.2)
    K, dofs = dense_K(m)
    np.testing.assert_array_equal(spin_fibres(m, dofs)[0], [0])      # the edge (0, 1) only
    assert nullity(K) == 6 + 1
    assert np.abs(K @ network_rigid_body_modes(m, dofs)).max() < 1e-12 * np.abs(K).max()
    m.fix[0, 3] = True                                                # clamp vertex 0
    assert len(spin_fibres(m, make_dofs(m))[0]) == 0
    m = tetrahedron(joint=joint, k_theta=0.0)                         # a spring of k_theta = 0
    np.testing.assert_array_equal(spin_fibres(m, make_dofs(m))[0], [0, 1, 3])   # not welded


@pytest.mark.parametrize("bent", [False, True])
def test_spins_removed_not_floppy_mechanisms_still_refused(bent):
    """Through the production solver: the spins make the supported
    tetrahedron singular; with them removed it solves, unless a bent fibre
    leaves its crank mechanism."""
    m = tetrahedron(bent=bent)
    m.fix[[0, 1, 2], :3] = True
    dofs = make_dofs(m)
    with pytest.raises(FloppyNetworkError):
        make_solver(element_system(m, dofs))
    reduced, spins = remove_spins(m, dofs)
    np.testing.assert_array_equal(spins, [1, 2, 3, 4, 5] if bent else np.arange(6))
    if bent:
        with pytest.raises(FloppyNetworkError):
            make_solver(element_system(m, reduced))
    else:
        S = element_system(m, reduced)
        f = np.random.default_rng(0).normal(size=reduced.n_dof)
        x, info = make_solver(S).solve(f)
        assert info.residual.max() < 1e-10 and np.abs(S @ x - f).max() < 1e-10 * np.abs(f).max()


def test_bent_fibre_keeps_its_mechanism():
    """A bent fibre between two ball joints has no spin but turns about its
    chord (a real mechanism): it is not removed."""
    m = tetrahedron(bent=True)
    K, dofs = dense_K(m)
    np.testing.assert_array_equal(spin_fibres(m, dofs)[0], [1, 2, 3, 4, 5])
    assert nullity(K) == 6 + 5 + 1
    reduced, _ = remove_spins(m, dofs)
    assert nullity(dense_K(m, reduced)[0]) == 7


def test_straight_within_rounding_spins():
    """A short segment's direction is off by rounding / its length, far more
    than 1e-12: straightness is judged by offsets, so the fibre still spins."""
    m = tetrahedron(short=1e-7)
    v = m.segment_vectors()
    t = v / np.linalg.norm(v, axis=1)[:, None]
    assert np.linalg.norm(np.cross(t[1], t[0])) > 1e-12
    K, dofs = dense_K(m)
    fibres, _ = spin_fibres(m, dofs)
    np.testing.assert_array_equal(fibres, np.arange(6))
    S = spin_modes(m, dofs, fibres).toarray()
    assert np.abs(K @ S).max() < 1e-12 * np.abs(K).max()


def random_network(seed, Q=np.eye(3)):
    """Five curved fibres through 9 random nodes, crosslinks of all three
    kinds; node 0 clamped, nodes 1 and 2 pinned; rotated by ``Q``."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(size=(9, 3))
    chains = [[0, 3, 4, 5], [1, 3, 6], [2, 4, 6, 7], [5, 7, 8, 1], [2, 8, 3, 0]]
    joint = np.array([HINGED, HINGED, WELDED, WELDED, SPRING, HINGED, SPRING, WELDED, HINGED])
    m = model(pts @ Q.T, chains, joint=joint, k_theta=0.05, mu=np.linspace(1, 2, 14),
              kappa=np.linspace(0.01, 0.03, 14), kappa_t=np.linspace(0.02, 0.005, 14))
    m.fix[0] = True
    m.fix[[1, 2], :3] = True
    return m, rng


def test_rotated_network_same_energies_rotated_displacements():
    Q = random_rotation(7)
    out = []
    for R in (np.eye(3), Q):
        m, rng = random_network(3, R)
        dofs = make_dofs(m)
        assert dofs.n_springs > 0 and dofs.n_springs % 3 == 0
        assert len(spin_fibres(m, dofs)[0]) == 0
        S = element_system(m, dofs)
        K = S.csr().toarray()
        assert nullity(K) == 0
        f = np.zeros(dofs.n_dof)
        f[dofs.trans[3:]] = rng.normal(size=(6, 3)) @ R.T
        rot = dofs.elem[:, dofs.rotation_columns(1)]
        f[rot[[0, 4, 9]]] = rng.normal(size=(3, 3)) @ R.T
        x = np.linalg.solve(K, f)
        d = element_displacements(S.edofs, x)
        p = np.einsum("eri,ei->er", S.F, d) ** 2 * 0.5 * S.k
        ns = len(m.segments)
        terms = [p[:ns, sl].sum(axis=1) for sl in TERMS[3].values()]
        terms.append(p[ns:, 0].reshape(-1, 3).sum(axis=1))   # a spring pair: its 3 components
        out.append((x[dofs.trans[3:]], x[rot[rot[:, 0] >= 0]], terms, f @ x))
    (u0, r0, e0, w0), (u1, r1, e1, w1) = out
    np.testing.assert_allclose(w1, w0, rtol=1e-12)
    for a, b in zip(e0, e1):
        np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-12 * w0)
    np.testing.assert_allclose(u1, u0 @ Q.T, rtol=0, atol=1e-10 * np.abs(u0).max())
    np.testing.assert_allclose(r1, r0 @ Q.T, rtol=0, atol=1e-10 * np.abs(r0).max())


def test_planar_network_is_the_2d_frame():
    """A 2D problem embedded at z = 0: the 3D stiffness restricted to
    ``(ux, uy, rz)`` is the 2D stiffness, springs and supports included."""
    rng = np.random.default_rng(5)
    pts = rng.uniform(size=(12, 2))
    fibres = [[0, 1, 2, 3], [4, 1, 5], [6, 2, 7, 3], [8, 9, 10, 11], [0, 9, 5]]
    p = Problem.from_fibres(pts, fibres, joint="spring", k_theta=0.3, mu=[1, 2, 3, 4, 5],
                            kappa=[0.1, 0.2, 0.05, 0.1, 0.3])
    p.joint[[1, 2, 5]] = [HINGED, WELDED, HINGED]
    p.fix[0] = True
    p.fix[8, 1] = p.fix[11, 2] = True
    d2 = make_dofs(p)
    K2 = element_system(p, d2).csr().toarray()
    fix3 = np.column_stack([p.fix[:, :2], np.zeros(len(pts), bool), p.fix[:, 2]])
    m = Model3(np.column_stack([pts, np.zeros(len(pts))]), p.segments, p.filament, fix3,
               p.joint, p.k_theta, mu=p.mu, kappa=p.kappa, kappa_t=0.7)
    d3 = make_dofs(m)
    K3 = element_system(m, d3).csr().toarray()
    cols = [0, 1, 5, 6, 7, 11]                              # (ux, uy, rz)_a, (ux, uy, rz)_b
    to3 = np.full(d2.n_dof, -1)
    ok = d2.elem >= 0
    to3[d2.elem[ok]] = d3.elem[:, cols][ok]
    assert (to3 >= 0).all() and len(np.unique(to3)) == d2.n_dof
    assert d3.n_springs == 3 * d2.n_springs
    np.testing.assert_allclose(K3[np.ix_(to3, to3)], K2, rtol=0, atol=1e-14 * np.abs(K2).max())


def test_spin_fixed_solution_is_the_minimum_norm_one():
    m = tetrahedron()
    m.fix[[0, 1, 2], :3] = True
    dofs = make_dofs(m)
    K = element_system(m, dofs).csr().toarray()
    fibres, fixed = spin_fibres(m, dofs)
    np.testing.assert_array_equal(fibres, np.arange(6))
    S = spin_modes(m, dofs, fibres).toarray()
    rng = np.random.default_rng(2)
    f = rng.normal(size=dofs.n_dof)
    f -= S @ np.linalg.solve(S.T @ S, S.T @ f)              # no torque on a free spin
    reduced, new = fix_dofs(dofs, fixed)
    np.testing.assert_array_equal(remove_spins(m, dofs)[0].elem, reduced.elem)
    Kr = element_system(m, reduced).csr().toarray()
    np.testing.assert_array_equal(Kr, K[np.ix_(new >= 0, new >= 0)])
    x = np.zeros(dofs.n_dof)
    x[new >= 0] = np.linalg.solve(Kr, f[new >= 0])
    assert np.all(x[fixed] == 0)
    np.testing.assert_allclose(K @ x, f, rtol=0, atol=1e-10 * np.abs(f).max())
    x_mn = np.linalg.lstsq(K, f, rcond=1e-10)[0]
    x_range = x - S @ np.linalg.solve(S.T @ S, S.T @ x)
    np.testing.assert_allclose(x_range, x_mn, rtol=0, atol=1e-9 * np.abs(x_mn).max())
    np.testing.assert_allclose(f @ x, f @ x_mn, rtol=1e-11)


def test_dof_layout_3d():
    m = tetrahedron(joint=np.r_[WELDED, np.zeros(9, np.int8)])
    m.fix[1, [0, 2]] = True
    m.fix[2, 3] = True
    dofs = make_dofs(m)
    assert dofs.trans.shape == (10, 3) and dofs.elem.shape == (12, 12)
    assert dofs.trans[1, 0] == -1 and dofs.trans[1, 2] == -1 and dofs.trans[1, 1] >= 0
    assert dofs.n_trans == 30 - 2
    # rotations: three consecutive components per incidence; vertex 0 welded
    # (one vector for its three fibres), vertex 2 clamped, midpoints continuous
    rot = np.concatenate([dofs.elem[:, 3:6], dofs.elem[:, 9:12]])
    free = rot[rot[:, 0] >= 0]
    assert np.all(np.diff(free, axis=1) == 1) and np.all((free[:, 0] - dofs.n_trans) % 3 == 0)
    n_inc = 1 + 3 * 2 + 6                     # vertex 0, vertices 1 and 3, midpoints
    assert dofs.n_rot == 3 * n_inc and dofs.n_dof == dofs.n_trans + dofs.n_rot
    assert np.all(dofs.elem[m.segments[:, 1] == 2][:, 9:] == -1)
    mid = make_dofs(m, midpoints=True)
    assert mid.mid.shape == (12, 6) and mid.n_dof == dofs.n_dof + 72
    Km = element_system(m, mid).csr().toarray()
    assert nullity(Km) == nullity(element_system(m, dofs).csr().toarray())


@pytest.mark.parametrize("shape", [(5, 4), (5, 1), (5,)])
def test_bad_dimension_is_one_line_error(shape):
    m = tetrahedron()
    m.points = np.zeros(shape)
    with pytest.raises(FemnetError, match="points must be"):
        make_dofs(m)


def test_fix_of_the_wrong_width_is_refused():
    m = tetrahedron()
    m.fix = np.zeros((10, 3), bool)
    with pytest.raises(FemnetError, match=r"fix must be \(n, 4\)"):
        make_dofs(m)


@pytest.mark.parametrize("dim", [2, 3])
def test_rigid_body_modes_skip_fixed_components(dim):
    """A node with some translations fixed: its free ones get the rigid
    motion, nothing is written for the fixed ones (2D and 3D alike)."""
    m = tetrahedron()
    if dim == 2:
        m = Problem.from_fibres(m.points[:, :2], [[0, 4, 1], [1, 5, 2], [2, 6, 0]])
    m.fix[1, 1] = True
    dofs = make_dofs(m)
    B = network_rigid_body_modes(m, dofs)
    x3 = np.column_stack([m.points, np.zeros((len(m.points), 3 - dim))])
    axes = np.eye(3)[2:] if dim == 2 else np.eye(3)
    expect = np.zeros_like(B)
    for i in range(len(m.points)):
        for c in range(dim):
            if dofs.trans[i, c] >= 0:
                expect[dofs.trans[i, c], c] = 1.0
                expect[dofs.trans[i, c], dim:] = [np.cross(w, x3[i])[c] for w in axes]
    rot = np.concatenate([dofs.elem[:, dofs.rotation_columns(e)] for e in (0, 1)])
    expect[rot, dim + np.arange(len(axes))] = 1.0
    np.testing.assert_array_equal(B, expect)
    assert dofs.trans[1, 1] == -1


def test_element_system_forms_agree_in_3d():
    """Products, extended products, diagonal, full and lower triplets of the
    3D element form against one assembled matrix (springs, clamps, midpoints)."""
    m, rng = random_network(4)
    for mid in (False, True):
        dofs = make_dofs(m, midpoints=mid)
        S = element_system(m, dofs)
        assert S.F.shape[1:] == (6, 12) and S.edofs.shape[1] == 12
        K = S.csr().toarray()
        X = rng.normal(size=(dofs.n_dof, 3))
        np.testing.assert_allclose(S @ X, K @ X, rtol=0, atol=1e-12 * np.abs(K).max())
        np.testing.assert_allclose(np.asarray(S.matvec_extended(X), float), K @ X, rtol=0,
                                   atol=1e-12 * np.abs(K).max())
        np.testing.assert_allclose(S.diagonal(), np.diag(K), rtol=1e-14)
        r, c, v = S.triplets(lower=True)
        assert len(r) == S.n_lower_triplets() and np.all(r >= c)
        L = np.zeros_like(K)
        np.add.at(L, (r, c), v)
        np.testing.assert_allclose(L, np.tril(K), rtol=0, atol=1e-14 * np.abs(K).max())
        np.testing.assert_allclose(K, K.T, rtol=0, atol=1e-14 * np.abs(K).max())


def test_spins_with_explicit_midpoints():
    m = tetrahedron()
    dofs = make_dofs(m, midpoints=True)
    K = element_system(m, dofs).csr().toarray()
    fibres, _ = spin_fibres(m, dofs)
    np.testing.assert_array_equal(fibres, np.arange(6))
    S = spin_modes(m, dofs, fibres).toarray()
    assert np.abs(K @ S).max() < 1e-13 * np.abs(K).max()
    np.testing.assert_allclose((S ** 2).sum(axis=0), 3 + 2)   # unit axis at 3 nodes, 2 midpoints
    assert nullity(K) == 12
    assert nullity(element_system(m, remove_spins(m, dofs)[0]).csr().toarray()) == 6
