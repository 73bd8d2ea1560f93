"""femnet greens: reciprocity, the counter-force convention, translation invariance,
a periodic triangular lattice against an independent dense assembly, the
sources, and the results file."""

import numpy as np
import pytest

from femnet.bulk.tensor import pin_one_per_cluster
from femnet.ensemble.grid import Grid
from femnet.frame.assembly import element_system
from femnet.frame.dofs import make_dofs
from femnet.frame.elements import closed_form_bending
from femnet.frame.loads import dipole_columns, dipole_load
from femnet.greens.runner import (greens_network, make_greens_params, solve_sources, source_blocks,
                                  source_rng)
from femnet.greens.sources import crosslinks_on_two_filaments, draw_sources, force_columns
from femnet.network.periodic import make_periodic_network, periodic_lattice
from femnet.solvers import make_solver
from femnet.solvers.base import residuals


@pytest.fixture(scope="module")
def net():
    return make_periodic_network(15.0, 2.5, 7, lam=0.191, min_segment=1e-3)


def responses(net, nodes, fils, dipole=True):
    out = list(source_blocks(net, np.asarray(nodes), np.asarray(fils), dipole=dipole))
    assert len(out) == 1
    return out[0][3]


def lab_tensor(U, node, col_par, col_perp, n):
    """2x2 lab-frame response at ``node`` from the two force columns of a source with axis n."""
    F = np.column_stack([n, [-n[1], n[0]]])
    return np.column_stack([U[node, :, col_par], U[node, :, col_perp]]) @ np.linalg.inv(F)


def test_reciprocity_between_two_sources(net):
    nodes, fils = crosslinks_on_two_filaments(net)
    a, b = 3, len(nodes) // 2
    U = responses(net, nodes[[a, b]], fils[[a, b], [0, 1]])
    ang = net.filament_angle[fils[[a, b], [0, 1]]]
    na, nb = np.array([np.cos(ang[0]), np.sin(ang[0])]), np.array([np.cos(ang[1]), np.sin(ang[1])])
    M_ba = lab_tensor(U, nodes[b], 0, 2, na)      # at b, force at a
    M_ab = lab_tensor(U, nodes[a], 1, 3, nb)      # at a, force at b
    assert np.abs(M_ba).max() > 1e-4
    np.testing.assert_allclose(M_ba, M_ab.T, rtol=1e-8, atol=1e-10 * np.abs(M_ba).max())


def test_counter_force_balances_and_pinning_is_exact(net):
    """Zero net force; the pinned solve minus its mean translation satisfies
    equilibrium at every node of the unpinned network, the pinned one included."""
    nodes, fils = crosslinks_on_two_filaments(net)
    nd, fl = nodes[:3], fils[:3, 0]
    full = make_dofs(net)                                   # periodic net: nothing pinned
    Bf = force_columns(net, full, nd, fl)
    for c in range(2):
        assert np.abs(Bf[full.trans[:, c]].sum(axis=0)).max() < 1e-16 * net.n_nodes * 10
    np.testing.assert_allclose(Bf[full.trans[nd, 0], np.arange(3)],
                               np.cos(net.filament_angle[fl]) * (1 - 1 / net.n_nodes), rtol=1e-13)
    pnet = pin_one_per_cluster(net)
    pd = make_dofs(pnet)
    Kp = element_system(pnet, pd)
    X, _ = make_solver(Kp, ("cholmod", {})).solve(force_columns(pnet, pd, nd, fl))
    x = np.zeros((full.n_dof, X.shape[1]))
    free = pd.trans[:, 0] >= 0
    x[full.trans[free].ravel()] = X[pd.trans[free].ravel()]
    x[full.n_trans:] = X[pd.n_trans:]                        # rotations keep their order
    for c in range(2):
        x[full.trans[:, c]] -= x[full.trans[:, c]].mean(axis=0)
    Kf = element_system(net, full)
    d = 1 / np.sqrt(Kf.diagonal())
    assert residuals(Kf, x, Bf, d).max() < 1e-8               # scaled: forces and torques alike
    pin = full.trans[pnet.boundary].ravel()                   # the pinned node is in equilibrium too
    R = (Kf @ x - Bf)[pin] * d[pin, None]
    assert np.abs(R).max() < 1e-8 * np.linalg.norm(Bf * d[:, None], axis=0).max()
    assert residuals(Kf, x - x.mean(0), Bf, d).max() > 1e-3   # and the check can fail
    U = responses(net, nd, fl, dipole=False)
    np.testing.assert_allclose(U[:, :, :6], x[full.trans], rtol=0, atol=1e-12 * np.abs(x).max())
    assert np.isnan(U[:, :, 6:]).all()


def translated(net, t):
    pts = (net.points + t) % net.box
    v = net.segment_vectors()
    a, b = net.segments.T
    shift = np.round((v - (pts[b] - pts[a])) / net.box).astype(np.int64)
    return type(net)(**{**net.__dict__, "points": pts, "shift": shift})


def test_translating_the_box_origin_gives_the_same_accumulators(net):
    rng = np.random.default_rng(0)
    nodes, fils = draw_sources(net, rng, 6)
    grid = Grid(R=1.25, nr=10, nt=16, nc=7)
    a = solve_sources(net, nodes, fils, grid)
    tnet = translated(net, np.array([0.731, 1.377]))
    np.testing.assert_allclose(tnet.segment_vectors(), net.segment_vectors(), atol=1e-12)
    b = solve_sources(tnet, nodes, fils, grid)
    # nodes on the source's own filament lie on the angular bin edge theta = 0
    # (as in a disc ensemble), where rounding picks the side: compare the polar
    # sums over angle; nc is odd, so no Cartesian edge lies on the axis
    a["polar"], b["polar"] = a["polar"].sum(axis=1), b["polar"].sum(axis=1)
    for k in a:
        np.testing.assert_allclose(b[k], a[k], rtol=1e-8, atol=1e-10 * np.abs(a[k]).max(), err_msg=k)
    assert a["polar"][..., 0].sum() > 0


def dense_lattice_solution(lat, node, fil, force):
    """Textbook frame (bar + Euler-Bernoulli beam) assembled densely, loop by
    loop, with its own dof numbering; force ``force`` at ``node`` balanced
    evenly, and the motor step on ``fil`` at ``node``; minimum-norm solution
    (zero mean translation).  Returns node displacements (n, 2) of both."""
    n = lat.n_nodes
    inc = {}
    for s, (a, b) in enumerate(lat.segments):
        for v in (a, b):
            inc.setdefault((int(lat.filament[s]), int(v)), 2 * n + len(inc))
    N = 2 * n + len(inc)
    K = np.zeros((N, N))
    f_force = np.zeros(N)
    f_dip = np.zeros(N)
    for s, (a, b) in enumerate(lat.segments):
        v = lat.points[b] + lat.shift[s] * lat.box - lat.points[a]
        l = np.hypot(*v)
        t = v / l
        nrm = np.array([-t[1], t[0]])
        T = np.zeros((6, 6))
        T[0, :2], T[1, :2], T[2, 2] = t, nrm, 1
        T[3, 3:5], T[4, 3:5], T[5, 5] = t, nrm, 1
        kl = np.zeros((6, 6))
        kl[np.ix_([0, 3], [0, 3])] = lat.mu / l * np.array([[1, -1], [-1, 1]])
        kl[np.ix_([1, 2, 4, 5], [1, 2, 4, 5])] = closed_form_bending(l, lat.kappa)
        kg = T.T @ kl @ T
        fi = int(lat.filament[s])
        idx = [2 * a, 2 * a + 1, inc[(fi, int(a))], 2 * b, 2 * b + 1, inc[(fi, int(b))]]
        K[np.ix_(idx, idx)] += kg
        if fi == fil and node in (a, b):
            d0 = np.zeros(6)
            ang = lat.filament_angle[fil]
            sl = slice(0, 2) if node == a else slice(3, 5)
            d0[sl] = [np.cos(ang), np.sin(ang)]
            f_dip[idx] -= kg @ d0
    f_force[0:2 * n:2] = -force[0] / n
    f_force[1:2 * n:2] = -force[1] / n
    f_force[2 * node:2 * node + 2] += force
    u = np.linalg.lstsq(K, np.column_stack([f_force, f_dip]), rcond=1e-12)[0]
    return u[:2 * n].reshape(n, 2, 2), f_force, u[:, 0]


def test_triangular_lattice_against_independent_dense_assembly():
    lat = periodic_lattice(6, (6.0, 6.0 * np.sqrt(3) / 2), angles_deg=(0.0, 60.0, 120.0), l_b=0.05)
    node, fil = 14, int(lat.filament[np.nonzero(lat.segments[:, 0] == 14)[0][1]])
    U = responses(lat, [node], [fil])                      # columns: par, perp, dipole
    ang = lat.filament_angle[fil]
    n = np.array([np.cos(ang), np.sin(ang)])
    for col, f in ((0, n), (1, np.array([-n[1], n[0]]))):
        ref, _, _ = dense_lattice_solution(lat, node, fil, f)
        np.testing.assert_allclose(U[:, :, col], ref[:, :, 0], rtol=0, atol=1e-9 * np.abs(ref).max())
        if col == 0:
            np.testing.assert_allclose(U[:, :, 2], ref[:, :, 1], rtol=0, atol=1e-9 * np.abs(ref[:, :, 1]).max())
    # the response is not trivially small or rigid
    assert np.ptp(U[:, 0, 0]) > 1e-3


def test_dipole_columns_match_dipole_load(net):
    nodes, fils = crosslinks_on_two_filaments(net)
    dofs = make_dofs(net)
    rhs, elems, cols, d0 = dipole_columns(net, dofs, nodes[:4], fils[:4, 1])
    for c in range(4):
        one = dipole_load(net, dofs, node=nodes[c], filament=fils[c, 1])
        assert np.array_equal(rhs[:, c], one.rhs)
        assert sorted(one.imposed) == sorted(elems[cols == c].tolist())
    assert np.abs(rhs).sum(axis=0).min() > 0


def test_sources_uniform_over_two_filament_crosslinks(net):
    nodes, fils = crosslinks_on_two_filaments(net)
    assert len(nodes) > 100 and np.all(fils[:, 0] != fils[:, 1])
    for k, v in enumerate(nodes[:50]):                      # both filaments really pass through v
        on = net.filament[(net.segments == v).any(axis=1)]
        assert set(np.unique(on)) == set(fils[k])
    p = make_greens_params(15.0, 2.5, 40, 7, lam=0.191)
    assert greens_network(p, 0).n_nodes == net.n_nodes      # network 0 = bulk seed 7
    nd, fl = draw_sources(net, source_rng(p, 0), 40)
    nd2, fl2 = draw_sources(net, source_rng(p, 0), 40)
    assert np.array_equal(nd, nd2) and np.array_equal(fl, fl2) and len(set(nd)) == 40
    k = np.searchsorted(nodes, nd)
    which = (fils[k, 1] == fl).astype(int)
    assert np.all(fils[k, which] == fl) and 0 < which.sum() < 40


def test_triangular_lattice_far_field_is_the_periodic_continuum():
    """End to end, the engine's convention against the continuum's: far from the
    source a periodic triangular lattice responds like the periodic sheet with
    its own moduli (G = sqrt3/4 mu/a, nu = 1/3 for stretching), no free parameter."""
    from femnet.bulk.moduli import moduli
    from femnet.bulk.tensor import elastic_tensor
    from femnet.continuum.periodic import periodic_greens
    from femnet.network.periodic import minimum_image
    n = 24
    lat = periodic_lattice(n, (float(n), n * np.sqrt(3) / 2), angles_deg=(0.0, 60.0, 120.0), l_b=0.05)
    m = moduli(elastic_tensor(lat).C)
    np.testing.assert_allclose([m["G"], m["nu"]], [np.sqrt(3) / 4, 1 / 3], rtol=1e-3)
    fil = int(lat.filament[np.nonzero(lat.segments[:, 0] == 0)[0][0]])
    U = responses(lat, [0], [fil])
    ang = lat.filament_angle[fil]
    F = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    G = np.einsum("nij,jk->nik", U[:, :, :2], np.linalg.inv(F))
    x = minimum_image(lat.points - lat.points[0], lat.box)
    r = np.hypot(*x.T)
    err = []
    for rmin in (3, 8):
        Gc = periodic_greens(x[r > rmin], lat.box, m["nu"], m["G"])
        err.append(np.abs(G[r > rmin] - Gc).max() / np.abs(Gc).max())
    assert err[0] < 0.025 and err[1] < 0.6 * err[0], err


def test_chunked_segment_energies_equal_per_column_energies(net, monkeypatch):
    """The chunked many-column energies (frame.energy.column_energies) against
    the frame's one-column ``view_energies`` of each column, dipole shifts
    included, over chunk edges."""
    import femnet.frame.energy as energy
    from femnet.frame.energy import column_energies, element_displacements, view_energies
    monkeypatch.setattr(energy, "CHUNK", 50)
    p = pin_one_per_cluster(net)
    s = element_system(p, make_dofs(p))
    rng = np.random.default_rng(5)
    X = rng.standard_normal((s.n_dof, 5))
    elems = np.array([3, 49, 50, 120])
    cols = np.array([0, 1, 1, 2])
    d0 = rng.standard_normal((4, 6))
    E = column_energies(s, X, (elems, cols + 2, d0))
    for j in range(5):
        sel = cols + 2 == j
        imposed = (elems[sel], d0[sel]) if sel.any() else None
        d = element_displacements(s.edofs, X[:, j], imposed)
        st, be, _ = view_energies(s, d, p.n_segments)
        np.testing.assert_allclose(E["stretch"][:, j], st, rtol=1e-12, atol=0)
        np.testing.assert_allclose(E["bend"][:, j], be, rtol=1e-12, atol=1e-300)