"""3D generators: random rods (capture distance, closed-form density, periodic
images, pruning, seeds) and SC/FCC lattices."""

import numpy as np
import pytest

from femnet.errors import FemnetError
from femnet.network.rods3d import (Rods, closest_approach, contacts_per_rod, deposit_rods,
                                   excluded_volume, find_contacts, make_rod_network, rod_number,
                                   winding_rank3, windings3)


def _seg_dist_sampled(c1, t1, c2, t2, h, n=401):
    """Independent upper bound of the segment distance: points sampled on segment 1,
    exact point-to-segment distance to segment 2.  Within ``h/(n-1)`` of the truth."""
    s = np.linspace(-h, h, n)
    p = c1[..., None, :] + s[:, None] * t1[..., None, :]                 # (..., n, 3)
    q = p - c2[..., None, :]
    u = np.clip(np.einsum("...nj,...j->...n", q, t2), -h, h)
    return np.min(np.linalg.norm(q - u[..., None] * t2[..., None, :], axis=-1), axis=-1)


def test_closest_approach_against_sampling():
    rng = np.random.default_rng(3)
    k = 400
    t1 = rng.standard_normal((k, 3))
    t2 = rng.standard_normal((k, 3))
    t2[:40] = t1[:40] * np.sign(rng.standard_normal(40))[:, None]     # exactly parallel pairs
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 /= np.linalg.norm(t2, axis=1, keepdims=True)
    d = rng.uniform(-0.8, 0.8, (k, 3))
    h = np.full(k, 0.5)
    s, u, gap = closest_approach(d, t1, h, t2, h)
    assert np.all(np.abs(s) <= 0.5) and np.all(np.abs(u) <= 0.5)
    np.testing.assert_allclose(gap, d + u[:, None] * t2 - s[:, None] * t1, atol=1e-15)
    dist = np.linalg.norm(gap, axis=1)
    ref = _seg_dist_sampled(np.zeros((k, 3)), t1, d, t2, 0.5, n=2001)
    assert np.all(dist <= ref + 1e-12)                  # never above a point pair's distance
    assert np.all(ref - dist <= 0.5 / 2000 + 1e-12)     # and within the sampling bound


def _brute_pairs(rods, D, n=401):
    """O(N^2) over all 27 images, sampled: (N, N) upper bound of the distance."""
    N, h = len(rods), 0.5 * rods.L
    c, t = rods.centres, rods.tangents
    best = np.full((N, N), np.inf)
    for img in np.array(np.meshgrid(*[[-1, 0, 1]] * 3, indexing="ij")).reshape(3, -1).T:
        c2 = c + img * rods.box
        dd = _seg_dist_sampled(np.broadcast_to(c[:, None], (N, N, 3)), np.broadcast_to(t[:, None], (N, N, 3)),
                               np.broadcast_to(c2[None], (N, N, 3)), np.broadcast_to(t[None], (N, N, 3)), h, n)
        best = np.minimum(best, dd)
    np.fill_diagonal(best, np.inf)
    return best


def test_contacts_against_brute_force():
    rods = deposit_rods(40, [2.5, 2.6, 2.45], 1.0, np.random.default_rng(11))
    D = 0.2
    con = find_contacts(rods, D)
    assert len(con.pairs) > 20
    assert np.all(con.pairs[:, 0] < con.pairs[:, 1])
    assert np.all(con.dist <= D)
    best = _brute_pairs(rods, D)
    tol = 0.5 / 400
    found = np.zeros_like(best, bool)
    found[con.pairs[:, 0], con.pairs[:, 1]] = True
    iu = np.triu_indices(len(rods), 1)
    assert not np.any((best[iu] < D) & ~found[iu])           # nothing missed
    assert not np.any(found[iu] & (best[iu] > D + tol))      # nothing spurious
    ref = best[con.pairs[:, 0], con.pairs[:, 1]]
    assert np.all(con.dist <= ref + 1e-12) and np.all(ref - con.dist <= tol)
    # the node: midpoint of the closest points, which lie on the rods at arc s
    pi = rods.centres[con.pairs[:, 0]] + con.s[:, :1] * rods.tangents[con.pairs[:, 0]]
    pj = rods.centres[con.pairs[:, 1]] + con.s[:, 1:] * rods.tangents[con.pairs[:, 1]]
    dv = pj - pi
    dv -= rods.box * np.round(dv / rods.box)
    np.testing.assert_allclose(dv, con.gap, atol=1e-12)
    e = (con.xy - pi - 0.5 * dv)
    e -= rods.box * np.round(e / rods.box)
    np.testing.assert_allclose(e, 0, atol=1e-12)
    assert np.all((con.xy >= 0) & (con.xy < rods.box))


def test_contacts_do_not_depend_on_pieces():
    rods = deposit_rods(300, 2.3, 1.0, np.random.default_rng(5))
    ref = find_contacts(rods, 0.03, pieces=1)
    for P in (3, 17, None):
        c = find_contacts(rods, 0.03, pieces=P)
        np.testing.assert_array_equal(c.pairs, ref.pairs)
        np.testing.assert_allclose(c.s, ref.s, atol=1e-12)
        np.testing.assert_allclose(c.dist, ref.dist, atol=1e-12)


def test_contact_across_the_box_face():
    box = np.array([3.0, 3.0, 3.0])
    # rod 0 along x ends past the face x = 3; rod 1 along y sits near x = 0.1 (image x = 3.1)
    c = np.array([[2.8, 1.0, 1.0], [0.1, 1.0, 1.05]])
    t = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    con = find_contacts(Rods(c, t, 1.0, box), 0.1)
    assert con.pairs.tolist() == [[0, 1]]
    np.testing.assert_allclose(con.s, [[0.3, 0.0]], atol=1e-12)
    np.testing.assert_allclose(con.dist, [0.05], atol=1e-12)
    np.testing.assert_allclose(con.xy, [[0.1, 1.0, 1.025]], atol=1e-12)   # wrapped into the box
    # and across the corner in all three coordinates
    c = np.array([[2.9, 2.9, 2.95], [0.05, 0.05, 0.02]])
    t = np.array([[1.0, 1.0, 0], [1.0, -1.0, 0.3]])
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    con = find_contacts(Rods(c, t, 1.0, box), 0.2)
    assert con.pairs.tolist() == [[0, 1]]
    ref = _brute_pairs(Rods(c, t, 1.0, box), 0.2, n=4001)[0, 1]
    assert 0 <= ref - con.dist[0] <= 0.5 / 4000


@pytest.mark.parametrize("D", [0.2, 0.02])
def test_capture_closed_form_monte_carlo(D):
    """Mean crosslinks per rod against (N - 1) V_ex / V, tolerance from the sample."""
    rng = np.random.default_rng(np.random.SeedSequence(2024))
    box, N = np.array([2.5, 2.45, 2.55]), 60 if D > 0.1 else 300
    V = np.prod(box)
    per_rod = np.array([2 * len(find_contacts(deposit_rods(N, box, 1.0, rng), D).pairs) / N
                        for _ in range(150)])
    mean, se = per_rod.mean(), per_rod.std(ddof=1) / np.sqrt(len(per_rod))
    pred = contacts_per_rod(N, V, 1.0, D)
    assert abs(mean - pred) < 4 * se, (mean, pred, se)
    # the leading term alone (n pi D L^2 / 2) is off by far more than the noise at D = 0.2
    if D > 0.1:
        assert abs(mean - (N - 1) * 0.5 * np.pi * D / V) > 20 * se


def test_density_inversion_and_measured_lc():
    n, D = rod_number(8.0, [2.2, 2.3, 2.25])
    assert D == pytest.approx(0.05 / 8)
    V = 2.2 * 2.3 * 2.25
    from femnet.network.density import nu_from_L_over_lc
    assert contacts_per_rod(n, V, 1.0, D) == pytest.approx(nu_from_L_over_lc(8.0), rel=2 * excluded_volume(1, D) / V)
    net = make_rod_network(8.0, [2.2, 2.3, 2.25], 7, l_b=0.02)
    # measured mean spacing (before pruning): statistical error from the gaps, plus the
    # O(D/L) share of crosslinks at rod ends
    assert abs(net.l_c * 8.0 - 1) < 0.03


def test_network_layout_pruning_and_shifts():
    net = make_rod_network(10.0, 2.2, np.random.SeedSequence(9), lam=0.5, capture=0.01)
    m, n = net.n_segments, net.n_nodes
    assert net.points.shape == (n, 3) and net.shift.shape == (m, 3) and net.box.shape == (3,)
    assert net.filament_tangent.shape == (net.filament.max() + 1, 3)
    assert net.fix.shape == (n, 4)
    np.testing.assert_allclose(np.linalg.norm(net.filament_tangent, axis=1), 1, atol=1e-14)
    assert np.all((net.points >= 0) & (net.points < net.box))
    # no dangling end: every node on segments of at least two filaments
    a, b = net.segments.T
    deg = np.bincount(net.segments.ravel(), minlength=n)
    assert deg.min() >= 2
    pairs = np.unique(np.column_stack([np.concatenate([a, b]), np.tile(net.filament, 2)]), axis=0)
    assert np.bincount(pairs[:, 0], minlength=n).min() >= 2
    # segments follow their rods: length, direction, offset from the axis
    v = net.segment_vectors()
    t = net.filament_tangent[net.filament]
    assert np.all(np.linalg.norm(v, axis=1) <= net.L + net.capture)
    long = np.linalg.norm(v, axis=1) > 20 * net.capture
    assert np.all(np.einsum("ij,ij->i", v[long], t[long]) > 0)
    assert np.max(np.linalg.norm(np.cross(v, t), axis=1)) < 2 * net.capture
    # every kept cluster wraps in 3 independent directions
    w, lab = windings3(net.points, a, b, net.box)
    assert np.all(winding_rank3(w, lab[a], lab.max() + 1)[np.unique(lab)] == 3)


def test_seeds_reproducible():
    a = make_rod_network(8.0, 2.2, 123, l_b=0.01, capture=0.03)
    b = make_rod_network(8.0, 2.2, np.random.default_rng(123), l_b=0.01, capture=0.03)
    for k in ("points", "segments", "filament", "shift", "filament_tangent"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    ss = np.random.SeedSequence(77).spawn(2)
    c, d = (make_rod_network(8.0, 2.2, s, l_b=0.01, capture=0.03) for s in ss)
    c2 = make_rod_network(8.0, 2.2, np.random.SeedSequence(77).spawn(2)[0], l_b=0.01, capture=0.03)
    np.testing.assert_array_equal(c.points, c2.points)
    assert c.n_nodes != d.n_nodes or not np.array_equal(c.points, d.points)


def test_winding_rank3():
    w = np.array([[1, 0, 0], [2, 0, 0], [0, 1, 0], [0, 0, 0], [1, 1, 0], [0, 0, 1], [1, 0, 0]])
    lab = np.array([0, 0, 1, 1, 1, 2, 2])
    np.testing.assert_array_equal(winding_rank3(w, lab, 4), [1, 2, 2, 0])
    np.testing.assert_array_equal(winding_rank3(np.array([[1, 0, 0], [0, 1, 0], [1, 1, 1]]), np.zeros(3, int), 1), [3])


def test_bad_input():
    with pytest.raises(FemnetError, match="capture"):
        make_rod_network(10, 2.5, 0, l_b=0.1, capture=1.0)
    with pytest.raises(FemnetError, match="capture"):
        make_rod_network(10, 2.5, 0, l_b=0.1, capture=-0.01)
    with pytest.raises(FemnetError, match="box"):
        make_rod_network(10, 2.0, 0, l_b=0.1)
    with pytest.raises(FemnetError, match="L_over_lc"):
        make_rod_network(-1, 2.5, 0, l_b=0.1)
    with pytest.raises(FemnetError, match="L/l_c"):
        make_rod_network(2.5, 2.5, 0, l_b=0.1)
    with pytest.raises(FemnetError, match="wrap"):
        make_rod_network(10, 2.5, 0, l_b=0.1, wrap="both")
    with pytest.raises(FemnetError, match="seed"):
        make_rod_network(10, 2.5, None, l_b=0.1)
    with pytest.raises(FemnetError, match="wraps"):
        make_rod_network(3.5, 2.2, 0, l_b=0.1)                 # far below the threshold
