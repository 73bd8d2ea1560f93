"""3D generators: random rods (capture distance, closed-form density, periodic
images, pruning, seeds) and SC/FCC lattices."""

import numpy as np
import pytest

from femnet.errors import FemnetError, NoSpanningClusterError
from femnet.network.periodic import wrapping_rank
from femnet.network.rods3d import (Rods, closest_approach, contacts_per_rod, deposit_rods,
                                   excluded_volume, find_contacts, make_rod_network, rod_number,
                                   windings3)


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


def test_no_contacts():
    rods = Rods(np.array([[0.5, 0.5, 0.5], [1.5, 1.5, 1.5]]), np.eye(3)[:2], 1.0, np.full(3, 3.0))
    con = find_contacts(rods, 0.1)
    assert con.pairs.shape == (0, 2) and con.xy.shape == (0, 3)
    con = find_contacts(Rods(np.array([[0.5, 0.5, 0.5]]), np.eye(3)[:1], 1.0, np.full(3, 3.0)), 0.1)
    assert len(con.pairs) == 0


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
    from femnet.network.rods3d import nu_from_L_over_lc_capture
    # the crosslinks per rod whose spacing, end contacts included, is l_c (tests/test_capture3d.py)
    assert contacts_per_rod(n, V, 1.0, D) == pytest.approx(nu_from_L_over_lc_capture(8.0, D),
                                                           rel=2 * excluded_volume(1, D) / V)
    net = make_rod_network(8.0, [2.2, 2.3, 2.25], 7, l_b=0.02)
    # measured mean spacing (before pruning): statistical error from the gaps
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
    # default tie geometry: every rod exactly straight, ends tied to their nodes
    v = net.segment_vectors()
    t = net.filament_tangent[net.filament]
    l = np.linalg.norm(v, axis=1)
    np.testing.assert_allclose(np.cross(v, t), 0, atol=1e-14)
    assert np.all(np.einsum("ij,ij->i", v, t) >= net.min_segment * (1 - 1e-9))
    assert np.all(l <= net.L)
    off = np.linalg.norm(net.end_offset, axis=2)
    assert net.end_offset.shape == (m, 2, 3) and off.max() < 2 * net.capture
    assert np.median(off) <= 0.5 * net.capture
    # the segment ends lie on the rod axes: consecutive segments of a rod meet at one point
    ends_a = net.points[a] + net.end_offset[:, 0]
    ends_b = net.points[b] + net.shift * net.box + net.end_offset[:, 1]
    np.testing.assert_allclose(ends_b - ends_a, v, atol=1e-13)
    from femnet.network.rods3d import segment_tilt
    assert np.max(segment_tilt(net) * l) < 1e-14                # rounding of the end positions only
    # the same draw with kinked rods: same nodes and segments, ends at the nodes
    kink = make_rod_network(10.0, 2.2, np.random.SeedSequence(9), lam=0.5, capture=0.01, crosslink="midpoint")
    np.testing.assert_array_equal(kink.points, net.points)
    np.testing.assert_array_equal(kink.segments, net.segments)
    assert kink.end_offset is None
    vk = kink.segment_vectors()
    np.testing.assert_allclose(vk, v - net.end_offset[:, 1] + net.end_offset[:, 0]
                               + (kink.shift - net.shift) * net.box, atol=1e-13)
    lk = np.linalg.norm(vk, axis=1)
    assert np.all(lk <= net.L + net.capture)
    long = lk > 20 * net.capture
    assert np.all(np.einsum("ij,ij->i", vk[long], t[long]) > 0)
    assert np.max(np.linalg.norm(np.cross(vk, t), axis=1)) < 2 * net.capture
    tilt = segment_tilt(kink)
    assert np.all(tilt[long] < 2 * net.capture / lk[long]) and tilt.max() > 1e-3
    # every kept cluster wraps in 3 independent directions
    w, lab = windings3(net.points, a, b, net.box)
    assert np.all(wrapping_rank(w, lab[a], lab.max() + 1)[np.unique(lab)] == 3)
    stiff = net.with_stiffness(0.2)
    assert type(stiff).__name__ == "Network3D" and stiff.kappa == pytest.approx(0.04)
    np.testing.assert_array_equal(stiff.filament_tangent, net.filament_tangent)


def test_seeds_reproducible():
    a = make_rod_network(8.0, 2.2, 123, l_b=0.01, capture=0.03)
    b = make_rod_network(8.0, 2.2, np.random.default_rng(123), l_b=0.01, capture=0.03)
    for k in ("points", "segments", "filament", "shift", "filament_tangent", "end_offset"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    ss = np.random.SeedSequence(77).spawn(2)
    c, d = (make_rod_network(8.0, 2.2, s, l_b=0.01, capture=0.03) for s in ss)
    c2 = make_rod_network(8.0, 2.2, np.random.SeedSequence(77).spawn(2)[0], l_b=0.01, capture=0.03)
    np.testing.assert_array_equal(c.points, c2.points)
    assert c.n_nodes != d.n_nodes or not np.array_equal(c.points, d.points)


def test_wrapping_rank():
    w = np.array([[1, 0, 0], [2, 0, 0], [0, 1, 0], [0, 0, 0], [1, 1, 0], [0, 0, 1], [1, 0, 0]])
    lab = np.array([0, 0, 1, 1, 1, 2, 2])
    np.testing.assert_array_equal(wrapping_rank(w, lab, 4), [1, 2, 2, 0])
    np.testing.assert_array_equal(wrapping_rank(np.array([[1, 0, 0], [0, 1, 0], [1, 1, 1]]), np.zeros(3, int), 1), [3])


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
    with pytest.raises(FemnetError, match="crosslink"):
        make_rod_network(10, 2.5, 0, l_b=0.1, crosslink="glue")
    with pytest.raises(FemnetError, match="seed"):
        make_rod_network(10, 2.5, None, l_b=0.1)
    with pytest.raises(NoSpanningClusterError, match="wraps"):
        make_rod_network(3.5, 2.2, 0, l_b=0.1)                 # far below the threshold


# ---------------------------------------------------------------- lattices

from femnet.network.lattice3d import fcc, fcc_moduli, line_runs, simple_cubic, simple_cubic_moduli  # noqa: E402


def _fibre_chains(net):
    """Every fibre is a chain a -> b along +t: open (nodes = segments + 1) or a ring."""
    f = net.filament
    order = np.argsort(f, kind="stable")
    nseg = np.bincount(f)
    nodes = np.array([len(np.unique(net.segments[f == i])) for i in range(len(nseg))])
    assert np.all((nodes == nseg + 1) | (nodes == nseg))
    # within a fibre no node starts (or ends) two segments
    for col in (0, 1):
        key = f[order] * net.n_nodes + net.segments[order, col]
        assert len(np.unique(key)) == len(key)
    return nodes == nseg


@pytest.mark.parametrize("kind, n", [("sc", 3), ("sc", 4), ("fcc", 2), ("fcc", 3)])
def test_lattice_counts(kind, n):
    a = 0.8
    net = (simple_cubic if kind == "sc" else fcc)(n, a=a)
    per_site, bonds, l_bond, lines = ((1, 3, a, 3 * n * n) if kind == "sc"
                                      else (4, 24, a / np.sqrt(2), 12 * n * n))
    assert net.n_nodes == per_site * n ** 3 and net.n_segments == bonds * n ** 3
    np.testing.assert_allclose(net.segment_lengths(), l_bond, rtol=1e-14)
    np.testing.assert_allclose(net.box, n * a)
    deg = np.bincount(net.segments.ravel(), minlength=net.n_nodes)
    assert np.all(deg == (6 if kind == "sc" else 12))
    # no two segments join the same pair of nodes; 12 distinct FCC neighbours per site
    key = np.sort(net.segments, axis=1)
    assert len(np.unique(key, axis=0)) == net.n_segments
    # segments lie on their fibres, along +t; every intact line is a ring
    v, t = net.segment_vectors(), net.filament_tangent[net.filament]
    np.testing.assert_allclose(np.cross(v, t), 0, atol=1e-14)
    assert np.all(np.einsum("ij,ij->i", v, t) > 0)
    assert net.filament.max() + 1 == lines
    assert np.all(_fibre_chains(net))
    # sites sit on the lattice: positions in units of a/2 are integers
    np.testing.assert_allclose(net.points * 2 / a, np.round(net.points * 2 / a), atol=1e-12)


def test_bond_fibres_and_runs():
    net = fcc(2, fibres="bonds")
    assert net.filament.max() + 1 == net.n_segments == 24 * 8
    # runs along a cyclic line of 6 bonds: kept 1 1 0 1 0 1 -> runs {5, 0, 1}, {3}
    lab = line_runs(np.zeros(6, int), np.arange(6), np.array([1, 1, 0, 1, 0, 1], bool), 6)
    assert lab[0] == lab[1] == lab[5] and lab[3] != lab[0] and lab[2] == lab[4] == -1
    lab = line_runs(np.repeat([4, 9], 3), np.tile([0, 1, 2], 2), np.array([1, 1, 1, 0, 1, 0], bool), 3)
    assert len(set(lab[:3])) == 1 and lab[4] not in lab[:3] and lab[3] == lab[5] == -1


@pytest.mark.parametrize("kind", ["sc", "fcc"])
def test_dilution_fraction_and_reproducible(kind):
    make = simple_cubic if kind == "sc" else fcc
    p, n = 0.6, 4
    net = make(n, p=p, seed=3, prune=False)
    nb = (3 if kind == "sc" else 24) * n ** 3
    assert abs(net.n_segments / nb - p) < 4 * np.sqrt(p * (1 - p) / nb)
    again = make(n, p=p, seed=np.random.default_rng(3), prune=False)
    np.testing.assert_array_equal(net.points, again.points)
    np.testing.assert_array_equal(net.segments, again.segments)
    np.testing.assert_array_equal(net.filament, again.filament)
    assert not np.array_equal(make(n, p=p, seed=4, prune=False).segments, net.segments)
    _fibre_chains(net)
    # diluted lines fall apart into runs: more fibres than lines
    assert net.filament.max() + 1 > (3 * n * n if kind == "sc" else 12 * n * n)


def test_diluted_pruning():
    net = fcc(4, p=0.45, seed=1)
    raw = fcc(4, p=0.45, seed=1, prune=False)
    assert net.n_segments < raw.n_segments
    deg = np.bincount(net.segments.ravel(), minlength=net.n_nodes)
    assert deg.min() >= 2                                   # no dangling end
    w, lab = windings3(net.points, *net.segments.T, net.box)
    assert np.all(wrapping_rank(w, lab[net.segments[:, 0]], lab.max() + 1)[np.unique(lab)] == 3)
    _fibre_chains(net)
    with pytest.raises(NoSpanningClusterError, match="wraps"):
        fcc(3, p=0.1, seed=0)


def test_lattice_bad_input():
    with pytest.raises(FemnetError, match="n >= 3"):
        simple_cubic(2)
    with pytest.raises(FemnetError, match="p must"):
        fcc(2, p=1.5, seed=0)
    with pytest.raises(FemnetError, match="seed"):
        fcc(2, p=0.5)
    with pytest.raises(FemnetError, match="fibres"):
        fcc(2, fibres="rods")
    with pytest.raises(FemnetError, match="joint"):
        simple_cubic_moduli(1.0, 1.0, 1.0, joint="glued")
    with pytest.raises(FemnetError, match="k_theta"):
        simple_cubic_moduli(1.0, 1.0, 1.0, joint="spring")


def test_simple_cubic_moduli_closed_form():
    a, mu, kappa = 0.7, 2.0, 3e-3
    C = simple_cubic_moduli(a, mu, kappa, "welded")
    np.testing.assert_allclose(np.diag(C), [mu / a ** 2] * 3 + [6 * kappa / a ** 4] * 3)
    assert np.count_nonzero(C - np.diag(np.diag(C))) == 0
    assert np.all(simple_cubic_moduli(a, mu, kappa)[3:, 3:] == 0)          # hinged: floppy in shear
    s = [simple_cubic_moduli(a, mu, kappa, "spring", k)[5, 5] for k in (0.0, 1e-2, 1e12)]
    assert s[0] == 0 and 0 < s[1] < s[2] and s[2] == pytest.approx(C[5, 5], rel=1e-9)
    # the affine stretching tensor of the same lattice has the same normal part
    from femnet.analysis.affine3d import affine_tensor3d
    net = simple_cubic(3, a=a, mu=mu, l_b=np.sqrt(kappa / mu))
    Ca = affine_tensor3d(net)
    np.testing.assert_allclose(Ca[:3, :3], C[:3, :3], rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(Ca[3:, 3:], 0, atol=1e-15)


def test_fcc_moduli_closed_form():
    a, mu = 1.3, 0.7
    C = fcc_moduli(a, mu)
    c = np.sqrt(2) * mu / a ** 2
    assert C[0, 0] == pytest.approx(2 * c) and C[0, 1] == pytest.approx(c) and C[3, 3] == pytest.approx(c)
    for fibres in ("lines", "bonds"):
        np.testing.assert_allclose(affine_tensor3d(fcc(2, a=a, mu=mu, fibres=fibres)), C, rtol=1e-13, atol=1e-15)


def test_square_lattice_analogue_with_the_2d_solver(monkeypatch):
    """The derivation's steps in 2D (square lattice, welded) against femnet's 2D bulk solver:
    C11 = mu/a, C66 = 6 kappa/a^3."""
    from dataclasses import dataclass, fields

    import femnet.analysis.affine as affine2d
    from femnet.bulk.tensor import elastic_tensor
    from femnet.network.model import Network
    from femnet.network.periodic import periodic_lattice

    @dataclass
    class Welded(Network):
        @property
        def joint(self):
            return np.ones(len(self.points), np.int8)

    # the 2D bulk check C <= C_aff (stretching only) holds for hinged joints; welded
    # joints bend under the affine field, so lift that bound here
    monkeypatch.setattr(affine2d, "affine_tensor", lambda net, area: 1e6 * np.eye(3))
    a, n = 0.7, 4
    base = periodic_lattice(n, (n * a, n * a), (0.0, 90.0), l_b=0.05)
    sol = elastic_tensor(Welded(**{f.name: getattr(base, f.name) for f in fields(base)}))
    np.testing.assert_allclose(sol.C, np.diag([1 / a, 1 / a, 6 * base.kappa / a ** 3]), rtol=1e-10, atol=1e-14)


# ---------------------------------------------------------------- affine limit

from femnet.analysis.affine3d import (G_aff3d, affine_tensor3d, backbone_density3d,  # noqa: E402
                                      isotropic_affine, isotropic_fourth_moment,
                                      isotropic_moduli3d, strain_projection)


def test_fourth_moment_exact_quadrature():
    """Gauss-Legendre in cos(theta) x uniform phi integrates degree-4 moments exactly."""
    x, w = np.polynomial.legendre.leggauss(4)
    phi = 2 * np.pi * np.arange(8) / 8
    ct, ph = np.meshgrid(x, phi, indexing="ij")
    st = np.sqrt(1 - ct ** 2)
    t = np.stack([st * np.cos(ph), st * np.sin(ph), ct], -1).reshape(-1, 3)
    wt = np.repeat(w / 2, 8) / 8
    M = np.einsum("s,si,sj,sk,sl->ijkl", wt, t, t, t, t)
    np.testing.assert_allclose(M, isotropic_fourth_moment(), atol=1e-15)
    assert M[0, 0, 0, 0] == pytest.approx(1 / 5) and M[0, 0, 1, 1] == pytest.approx(1 / 15)


def test_affine_tensor_monte_carlo():
    rng = np.random.default_rng(8)
    t = rng.standard_normal((200_000, 3))
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    pp = np.einsum("si,sj->sij", strain_projection(t), strain_projection(t))
    mean, se = pp.mean(0), pp.std(0, ddof=1) / np.sqrt(len(t))
    ref = isotropic_affine(1.0)["C"]
    assert np.all(np.abs(mean - ref) < 4 * se + 1e-15)
    assert np.abs(mean - ref).max() > 0                     # a real sample, not the formula


def test_isotropic_affine_moduli():
    rho, mu = 3.7, 1.3
    m = isotropic_affine(rho, mu)
    C = m["C"]
    assert C[0, 0] == pytest.approx(rho * mu / 5) and C[0, 1] == pytest.approx(rho * mu / 15)
    assert C[3, 3] == pytest.approx(rho * mu / 15) and C[0, 3] == 0
    G, K, E, nu = isotropic_moduli3d(C)
    np.testing.assert_allclose([G, K, E, nu], [m["G"], m["K"], m["E"], m["nu"]], rtol=1e-14)
    np.testing.assert_allclose([G, K, E, nu], [rho * mu / 15, rho * mu / 9, rho * mu / 6, 0.25], rtol=1e-14)
    # isotropic projection of an anisotropic tensor: cubic SC stretching tensor
    G, K, E, nu = isotropic_moduli3d(np.diag([1.0, 1, 1, 0, 0, 0]))
    assert G == pytest.approx(1 / 5) and K == pytest.approx(1 / 3)       # (3*3 - 3)/30, C_iijj/9


def test_affine3d_reduces_to_2d_for_planar_networks():
    from femnet.analysis.affine import affine_tensor
    from femnet.network.model3d import Network3D
    from femnet.network.periodic import make_periodic_network

    net = make_periodic_network(12.0, (3.0, 3.5), seed=2, l_b=0.05)
    flat = Network3D(points=np.column_stack([net.points, np.zeros(net.n_nodes)]), segments=net.segments,
                     filament=net.filament, boundary=net.boundary, filament_angle=net.filament_angle,
                     shift=np.column_stack([net.shift, np.zeros(net.n_segments, int)]),
                     box=np.append(net.box, 1.0), mu=2.0)
    net.mu = 2.0
    C3 = affine_tensor3d(flat)
    C2 = affine_tensor(net, float(np.prod(net.box)))
    idx = [0, 1, 5]
    np.testing.assert_allclose(C3[np.ix_(idx, idx)], C2, rtol=1e-13)
    np.testing.assert_allclose(np.delete(np.delete(C3, idx, 0), idx, 1), 0, atol=1e-15)
    np.testing.assert_allclose(flat.segment_lengths(), net.segment_lengths(), rtol=1e-15)


def test_backbone_density_closed_form_against_rods():
    """Span between the outer crosslinks of every deposited rod against rho_b (before pruning)."""
    L_over_lc, box = 8.0, np.array([2.2, 2.25, 2.3])
    n, D = rod_number(L_over_lc, box)
    rods = deposit_rods(n, box, 1.0, np.random.default_rng(21))
    con = find_contacts(rods, D)
    f, s = con.pairs.ravel(), con.s.ravel()
    lo = np.full(n, np.inf)
    hi = np.full(n, -np.inf)
    np.minimum.at(lo, f, s)
    np.maximum.at(hi, f, s)
    span = np.where(np.isfinite(lo), hi - lo, 0.0)
    V = np.prod(box)
    rho = span.sum() / V
    se = span.std(ddof=1) * np.sqrt(n) / V
    pred = backbone_density3d(1.0, 1 / L_over_lc)
    # statistical error plus the O(D/L) share of crosslinks at rod ends
    assert abs(rho - pred) < 4 * se + 4 * D * pred, (rho, pred, se)
    assert G_aff3d(1.0, 1 / L_over_lc) == pytest.approx(pred / 15)
    # a pruned network carries less: affine tensor near-isotropic, G = rho_b mu / 15 exactly
    net = make_rod_network(L_over_lc, box, 21, l_b=0.01)
    C = affine_tensor3d(net)
    rho_net = net.segment_lengths().sum() / V
    assert rho_net < rho * 1.01
    G, K, E, nu = isotropic_moduli3d(C)
    assert G == pytest.approx(rho_net / 15, rel=1e-12) and nu == pytest.approx(0.25, rel=1e-12)
    np.testing.assert_allclose(C, isotropic_affine(rho_net)["C"], atol=0.05 * C[0, 0])


def _frame3d():
    try:
        from femnet.frame.dofs import DofMap
    except ImportError:
        return False
    return "dim" in getattr(DofMap, "__dataclass_fields__", {})


def _dense_bulk3d(net):
    """6 x 6 tensor of a small periodic 3D network: dense least squares, one node pinned,
    unit Voigt strains imposed through the periodic shifts (independent of the bulk code)."""
    from dataclasses import replace

    from femnet.analysis.affine3d import VOIGT
    from femnet.frame.assembly import element_system
    from femnet.frame.dofs import make_dofs

    pin = np.zeros(net.n_nodes, bool)
    pin[0] = True
    pnet = replace(net, boundary=pin)
    dofs = make_dofs(pnet)
    S = element_system(pnet, dofs)
    Ke, ed = S.Ke, S.edofs
    K = S.csr().toarray()
    v, m = net.segment_vectors(), net.n_segments
    ok = ed >= 0
    lam, Q = np.linalg.eigh(K)                                      # pseudo-inverse: K has zero modes
    inv = np.where(lam > 1e-11 * lam.max(), 1.0 / np.where(lam > 0, lam, 1.0), 0.0)
    D = []
    for i, j in VOIGT:
        E = np.zeros((3, 3))
        E[i, j] = E[j, i] = 1.0 if i == j else 0.5                 # engineering shear 1
        d0 = np.zeros((len(Ke), 12))
        d0[:m, 6:9] = v @ E.T                                       # end b sees E v
        rhs = np.zeros(dofs.n_dof)
        np.add.at(rhs, ed[ok], -np.einsum("eij,ej->ei", Ke, d0)[ok])
        x = Q @ (inv * (Q.T @ rhs))
        D.append(np.where(ok, x[np.maximum(ed, 0)], 0.0) + d0)
    D = np.array(D)
    W = np.einsum("kei,eij,lej->kl", D, Ke, D) / np.prod(net.box)
    return 0.5 * (W + W.T)


@pytest.mark.skipif(not _frame3d(), reason="needs the 3D frame element (femnet.frame with dim 3)")
@pytest.mark.parametrize("lattice, joint, fibres", [("sc", "hinged", "lines"), ("sc", "welded", "lines"),
                                                    ("sc", "spring", "lines"), ("fcc", "hinged", "lines")])
def test_lattice_moduli_with_the_3d_frame(lattice, joint, fibres):
    from dataclasses import dataclass, fields

    from femnet.frame.dofs import JOINT_KINDS
    from femnet.network.model3d import Network3D

    a, mu, l_b, k_theta = 0.8, 1.3, 0.07, 0.01

    @dataclass
    class Jointed(Network3D):
        @property
        def joint(self):
            return np.full(len(self.points), JOINT_KINDS[joint], np.int8)

        @property
        def k_theta(self):
            return np.full(len(self.points), k_theta)

    base = (simple_cubic(3, a=a, mu=mu, l_b=l_b, fibres=fibres) if lattice == "sc"
            else fcc(2, a=a, mu=mu, l_b=l_b, fibres=fibres))
    C = _dense_bulk3d(Jointed(**{f.name: getattr(base, f.name) for f in fields(base)}))
    ref = (simple_cubic_moduli(a, mu, mu * l_b ** 2, joint, k_theta) if lattice == "sc"
           else fcc_moduli(a, mu))
    np.testing.assert_allclose(C, ref, rtol=0, atol=1e-12 * ref[0, 0])


def _sparse_bulk3d(net):
    """6 x 6 tensor with sparse LU: one node pinned per cluster, straight-rod spins removed."""
    from dataclasses import replace

    import scipy.sparse.linalg as spla

    from femnet.analysis.affine3d import VOIGT
    from femnet.frame.assembly import element_system
    from femnet.frame.dofs import make_dofs
    from femnet.frame.nullspace import remove_spins
    from femnet.network.topology import component_labels

    lab = component_labels(net.n_nodes, *net.segments.T)
    pin = np.zeros(net.n_nodes, bool)
    pin[np.unique(lab, return_index=True)[1]] = True
    pnet = replace(net, boundary=pin)
    dofs, spins = remove_spins(pnet, make_dofs(pnet))
    S = element_system(pnet, dofs)
    Ke, ed = S.Ke, S.edofs
    v, m = net.segment_vectors(), net.n_segments
    ok = ed >= 0
    B, d0s = np.zeros((dofs.n_dof, 6)), []
    for c, (i, j) in enumerate(VOIGT):
        E = np.zeros((3, 3))
        E[i, j] = E[j, i] = 1.0 if i == j else 0.5
        d0 = np.zeros((len(Ke), 12))
        d0[:m, 6:9] = v @ E.T
        np.add.at(B[:, c], ed[ok], -np.einsum("eij,ej->ei", Ke, d0)[ok])
        d0s.append(d0)
    X = spla.splu(S.csr().tocsc()).solve(B)
    D = np.array([np.where(ok, X[np.maximum(ed, 0), c], 0.0) + d0s[c] for c in range(6)])
    W = np.einsum("kei,eij,lej->kl", D, Ke, D) / np.prod(net.box)
    return 0.5 * (W + W.T), len(spins)


@pytest.mark.skipif(not _frame3d(), reason="needs the 3D frame element (femnet.frame with dim 3)")
def test_stiff_rods_below_the_affine_bound_only_when_straight():
    """Stiff rods (l_b = L): with tie crosslinks (straight rods) C <= C_aff and nu near 1/4;
    with kinked rods (midpoint) the kinks bend under the affine field and C exceeds C_aff."""
    from femnet.analysis.affine3d import affine_tensor3d

    tie = make_rod_network(8.0, 2.25, 3, l_b=1.0, capture=0.1)
    C, n_spin = _sparse_bulk3d(tie)
    Ca = affine_tensor3d(tie)
    assert np.linalg.eigvalsh(Ca - C).min() > -1e-10 * Ca[0, 0]
    G, K, E, nu = isotropic_moduli3d(C)
    assert 0.7 < G / isotropic_moduli3d(Ca)[0] < 1 and abs(nu - 0.25) < 0.02
    assert n_spin == tie.filament.max() + 1                   # every rod straight: one spin each
    kink = make_rod_network(8.0, 2.25, 3, l_b=1.0, capture=0.1, crosslink="midpoint")
    Ck, _ = _sparse_bulk3d(kink)
    assert np.linalg.eigvalsh(affine_tensor3d(kink) - Ck).min() < -0.1 * Ca[0, 0]


def test_cli_writes_3d_networks_that_read_back(tmp_path):
    """``femnet network --dim 3``: rods and lattices round-trip through the npz file."""
    from dataclasses import fields

    from femnet.cli import main
    from femnet.io.npz import load_network
    from femnet.network import make_rod_network, simple_cubic
    assert main(["network", "--dim", "3", "--L-over-lc", "6", "--box", "2.2", "--l-b", "0.05",
                 "--seed", "3", "-o", str(tmp_path / "r.npz")]) == 0
    assert main(["network", "--dim", "3", "--lattice", "sc", "--cells", "3", "--bond-p", "0.8",
                 "--seed", "4", "-o", str(tmp_path / "s.npz")]) == 0
    for path, ref in ((tmp_path / "r.npz", make_rod_network(6, [2.2] * 3, 3, l_b=0.05)),
                      (tmp_path / "s.npz", simple_cubic(3, p=0.8, seed=4))):
        back = load_network(path)
        assert type(back).__name__ == "Network3D" and back.points.shape[1] == 3
        for f in fields(ref):
            a, b = getattr(ref, f.name), getattr(back, f.name)
            if a is None:
                assert b is None, f.name
            else:
                assert np.array_equal(np.asarray(a), np.asarray(b),
                                      equal_nan=np.asarray(a).dtype.kind == "f"), f.name


def test_cli_3d_network_flags_are_checked(tmp_path, capsys):
    from femnet.cli import main
    out = str(tmp_path / "x.npz")
    for argv, msg in ((["--box", "3"], "--box needs --dim 3"),
                      (["--dim", "3", "--R", "2"], "--R applies to 2D"),
                      (["--dim", "3", "--lattice", "sc", "--capture", "0.1"], "--capture applies"),
                      (["--dim", "3", "--lattice", "fcc", "--bond-p", "2"], "--bond-p"),
                      (["--dim", "3", "--box", "3", "3"], "one side or three")):
        assert main(["network", *argv, "-o", out]) != 0
        assert msg in capsys.readouterr().err


def test_solution_of_a_3d_network_reads_back_with_its_network(tmp_path):
    """The one solution file holds a 3D network's own fields (source), so it reloads
    as that Network3D; femnet solve refuses a network without an origin in one line."""
    from femnet.cli import main
    from femnet.frame.loads import LoadCase
    from femnet.frame.response import compile_model, solve
    from femnet.io.npz import load_solution, save_network, save_solution
    from femnet.network import simple_cubic
    net = simple_cubic(3, l_b=0.1, p=0.9, seed=5)
    net.boundary = np.zeros(net.n_nodes, bool)
    net.boundary[0] = True
    fm = compile_model(net)
    f = np.zeros(fm.dofs.n_dof)
    f[fm.dofs.trans[13, 0]] = 1.0
    (sol,) = solve(fm, [LoadCase("point", f, np.zeros((net.n_nodes, 3)),
                                 description={"load": "point"})], members=True)
    save_solution(tmp_path / "s.npz", sol)
    back, data = load_solution(tmp_path / "s.npz")
    assert type(back).__name__ == "Network3D" and back.lattice == "sc"
    np.testing.assert_array_equal(back.filament_tangent, net.filament_tangent)
    np.testing.assert_array_equal(data["displacement"], sol.displacement)
    assert data["rotation"].shape == (net.n_segments, 2, 3)
    assert abs(0.5 * f @ sol.x - sol.energy) < 1e-12 * sol.energy
    save_network(tmp_path / "n.npz", net)
    assert main(["solve", str(tmp_path / "n.npz"), "-o", str(tmp_path / "x.npz")]) != 0
