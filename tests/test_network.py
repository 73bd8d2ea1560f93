"""Network generation: crossings, density relation, disc geometry, pruning."""

import numpy as np
import pytest

from femnet.errors import FemnetError
from femnet.network import lc_over_L, make_disc_network, nu_from_L_over_lc
from femnet.network.density import q_from_L_over_lc, q_to_nu, stiffness
from femnet.network.sticks import deposit_box, deposit_disc, find_crossings, measure_lc


def _brute_force_crossings(sticks):
    t, c, L = sticks.tangents, sticks.centres, sticks.L
    found = set()
    n = len(sticks)
    for i in range(n):
        for j in range(i + 1, n):
            d = c[j] - c[i]
            if sticks.box is not None:
                d -= sticks.box * np.round(d / sticks.box)
            den = t[i, 0] * t[j, 1] - t[i, 1] * t[j, 0]
            si = (d[0] * t[j, 1] - d[1] * t[j, 0]) / den
            sj = (d[0] * t[i, 1] - d[1] * t[i, 0]) / den
            if abs(si) <= L / 2 and abs(sj) <= L / 2:
                found.add((i, j))
    return found


@pytest.mark.parametrize("periodic", [False, True])
def test_crossings_match_brute_force(periodic):
    rng = np.random.default_rng(5)
    s = deposit_box(150, (2.5, 2.2), 1.0, rng) if periodic else deposit_disc(150, 1.5, 1.0, rng)
    cr = find_crossings(s)
    assert set(map(tuple, cr.pairs)) == _brute_force_crossings(s)
    # the crossing point lies on both sticks
    t = s.tangents
    for k in (0, 1):
        p = s.centres[cr.pairs[:, k]] + cr.s[:, [k]] * t[cr.pairs[:, k]]
        if periodic:
            p %= s.box
            d = p - cr.xy
            d -= s.box * np.round(d / s.box)
        else:
            d = p - cr.xy
        assert np.abs(d).max() < 1e-12


def test_lc_closed_form_limits():
    assert np.isclose(lc_over_L(1e-4), 1 / 3, rtol=1e-3)  # two uniform points: L/3 apart
    nu = 200.0
    assert np.isclose(lc_over_L(nu), (1 - 1 / nu) / nu, rtol=1e-4)
    for target in (5.0, 29.1, 100.0):
        assert np.isclose(1 / lc_over_L(nu_from_L_over_lc(target)), target, rtol=1e-12)


@pytest.mark.parametrize("L_over_lc", [8.0, 29.1])
def test_lc_relation_against_generated_networks(L_over_lc):
    """Measured l_c and crossings per filament (nu = 2q/pi) match the closed form."""
    rng = np.random.default_rng(1)
    q = q_from_L_over_lc(L_over_lc)
    box = np.array([6.0, 6.0])
    lcs, nus = [], []
    for _ in range(4):
        s = deposit_box(int(round(q * box.prod())), box, 1.0, rng)
        cr = find_crossings(s)
        lcs.append(measure_lc(s, cr, np.ones(len(s), bool)))
        nus.append(2 * len(cr.pairs) / len(s))
    assert abs(np.mean(nus) / q_to_nu(q) - 1) < 0.02
    assert abs(1 / np.mean(lcs) / L_over_lc - 1) < 0.02


def test_stiffness_from_lambda_or_lb():
    l_c = 1 / 29.1
    l_b, kappa, lam = stiffness(l_c, lam=0.191)
    assert np.isclose(lam, 0.191) and np.isclose(kappa, l_b ** 2)
    assert 1.9e-4 < l_b < 2.1e-4          # the paper's l_b/L ~ 2e-4
    assert np.isclose(stiffness(l_c, l_b=l_b)[2], 0.191)
    with pytest.raises(FemnetError):
        stiffness(l_c, l_b=1e-3, lam=0.1)
    with pytest.raises(FemnetError):
        stiffness(l_c, lam=-1)


def test_disc_network_invariants(ref_net):
    net = ref_net
    r = np.hypot(*net.points.T)
    assert np.allclose(r[net.boundary], net.R)
    assert np.all(r[~net.boundary] < net.R)
    assert np.allclose(net.points[net.origin], 0.0)
    assert not net.boundary[net.origin]
    # the origin is a crosslink of both its filaments
    for f in net.origin_filaments:
        assert np.any((net.filament == f) & np.any(net.segments == net.origin, axis=1))
    # no dangling ends: every free node has at least two segments
    deg = np.bincount(net.segments.ravel(), minlength=net.n_nodes)
    assert deg[~net.boundary].min() >= 2
    # segments follow their filament's direction (up to the contraction of
    # ultra-short segments, which moves a node by less than a few thresholds)
    v = net.segment_vectors()
    t = np.column_stack([np.cos(net.filament_angle), np.sin(net.filament_angle)])[net.filament]
    assert np.allclose(np.einsum("ij,ij->i", v, t), np.hypot(*v.T), rtol=0,
                       atol=4 * net.min_segment)
    # every cluster touches the wall
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    a, b = net.segments.T
    _, lab = connected_components(coo_matrix((np.ones(len(a)), (a, b)), shape=(net.n_nodes,) * 2))
    assert set(lab) == set(lab[net.boundary])
    assert abs(net.L / net.l_c / 29.1 - 1) < 0.1
    assert net.segment_lengths().min() >= net.min_segment


def test_same_seed_same_network():
    a = make_disc_network(20.0, 0.6, seed=3, lam=0.2)
    b = make_disc_network(20.0, 0.6, seed=3, lam=0.2)
    c = make_disc_network(20.0, 0.6, seed=4, lam=0.2)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.segments, b.segments)
    assert a.n_nodes != c.n_nodes or not np.array_equal(a.points, c.points)


def test_contraction_is_the_rigid_limit():
    """A tiny threshold changes nothing; contracted segments vanish from the network."""
    a = make_disc_network(29.1, 1.0, seed=21, lam=0.191, min_segment=0.0)
    b = make_disc_network(29.1, 1.0, seed=21, lam=0.191, min_segment=1e-2)
    assert b.n_contracted > 0
    assert b.n_segments == a.n_segments - b.n_contracted
    assert b.segment_lengths().min() >= 1e-2 * (1 / 29.1) - 1e-15


@pytest.mark.parametrize("kw,msg", [
    (dict(L_over_lc=-1, R=1), "L_over_lc"),
    (dict(L_over_lc=29.1, R=0), "R"),
    (dict(L_over_lc=2.0, R=1), "L/l_c"),
    (dict(L_over_lc=3.5, R=5), "spans"),
])
def test_bad_input_raises_one_line_error(kw, msg):
    with pytest.raises(FemnetError, match=msg) as e:
        make_disc_network(seed=0, lam=0.2, **kw)
    assert "\n" not in str(e.value)
