"""Exact identities of active loads, per network, linear regime: the virial identity (forces
and moments), Betti reciprocity D : e = sum_i f_i . u^(e)(x_i), and A = the pair's axial strain
under a unit isotropic strain; A = 1 where the response to a uniform strain is affine."""

import numpy as np
import pytest

from femnet.analysis import active as am
from femnet.problem import Problem
from femnet.problem.active import KINDS, add_inclusion, place_load
from femnet.problem.convert import network_to_problem
from femnet.problem.linear import solve, solve_variants

TOL = 1e-9
#: the solver's energy-norm residual: 1e-13, below the default 1e-10, whose rounding of the
#: strained solutions alone reaches 6e-9 of |P| in D : e at lambda/L = 0.089
SOLVER = ("cholmod", {"tol": 1e-13})
#: unit boundary strains e = xx, yy, xy
STRAINS = (np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([[0.0, 0.0], [0.0, 1.0]]),
           np.array([[0.0, 0.5], [0.5, 0.0]]))
OPTS = dict(length=0.05, radius=0.1)


def strain_variants(p):
    """The problem under each unit strain: the wall moved by e x (disc) or the box strain e."""
    if p.box is not None:
        return [p.with_loads(strain=e) for e in STRAINS]
    wall = p.fix[:, 0]
    return [p.with_loads(prescribed=np.where(wall[:, None], p.points @ e.T, 0.0)) for e in STRAINS]


def loaded(p, seed, region):
    rng = np.random.default_rng(seed)
    return [place_load(p, kind, rng, force=(-1.0) ** k, region=region, **OPTS)
            for k, kind in enumerate(KINDS)]


def scale(sol):
    """Sum of the absolute terms of the members' virial (what rounding is relative to)."""
    return float(np.abs(sol.geometry.segment_vectors()).sum(axis=1) @
                 np.abs(am.segment_end_forces(sol)).sum(axis=1))


def check_identities(p, loads):
    sols = solve_variants(p, [q for q, _ in loads] + strain_variants(p), SOLVER)
    act, strained = sols[:len(loads)], sols[len(loads):]
    for (q, c), s in zip(loads, act):
        lhs, rhs = am.virial(s)
        assert np.abs(lhs - rhs).max() <= TOL * scale(s)
        P, D = am.local_dipole(s, c), am.boundary_dipole(s, c)
        size = np.abs(P).max()
        # the disc's wall form of D is the periodic form, by the virial identity
        np.testing.assert_allclose(D, P - am.member_virial(s), rtol=0, atol=TOL * scale(s))
        if p.box is None:
            torque, ext, ends = am.moment_balance(s)
            assert abs(torque + ext) <= TOL * scale(s) and abs(ext - ends) <= TOL * scale(s)
        for e, se in zip(STRAINS, strained):                      # Betti
            assert abs(np.sum(D * e) - am.reciprocal_work(s, se, c)) <= TOL * size
        m = am.active_measures(s, c, (0.1, 0.4))
        assert np.isclose(m["A"], np.trace(D) / np.trace(P), rtol=1e-14)
        if len(q.pair_force) == 1:                                # A = the pair's strain under e = 1
            eps = am.pair_strains(strained[0], q.pair_nodes) + am.pair_strains(strained[1], q.pair_nodes)
            assert abs(m["A"] - eps[0]) <= TOL * max(1.0, abs(eps[0]))
    for s in strained:
        # a wall displacement enters through element forces K_e d0 of up to ~1e9 on the shortest
        # segments (3e-5 l_c at lambda/L 0.089): the identity holds to their rounding
        lhs, rhs = am.virial(s)
        assert np.abs(lhs - rhs).max() <= max(TOL * scale(s), 1e-14 * np.abs(s.load.rhs).max())
    return act


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("lam", [0.089, 0.412])
def test_identities_on_disc_networks(seed, lam):
    from femnet.ensemble.runner import network_seed
    from femnet.network import make_disc_network
    p = network_to_problem(make_disc_network(29.1, R=1.0, seed=network_seed(5, seed), lam=lam))
    check_identities(p, loaded(p, seed, 0.25))


def test_identities_with_an_inclusion_that_imposes_its_contraction():
    from femnet.network import make_disc_network
    p = network_to_problem(make_disc_network(29.1, R=1.0, seed=4, lam=0.191))
    q = add_inclusion(p, (0.1, -0.05), 0.12, contraction=0.01)
    s = solve(q, SOLVER)
    lhs, rhs = am.virial(s)
    assert np.abs(lhs - rhs).max() <= TOL * scale(s)
    P, D = am.local_dipole(s, (0.1, -0.05)), am.boundary_dipole(s, (0.1, -0.05))
    np.testing.assert_allclose(D, P - am.member_virial(s), rtol=0, atol=TOL * scale(s))
    assert np.trace(P) < 0 and np.trace(D) < 0                  # a contraction is contractile
    wall = am.wall_nodes(s)
    assert wall.sum() == p.fix[:, 0].sum() and not wall[am.active_nodes(s)[0]].any()


@pytest.mark.parametrize("seed", [0, 1])
def test_identities_on_periodic_networks(seed):
    from femnet.network.periodic import make_periodic_network
    net = make_periodic_network(29.1, 2.5, seed, lam=0.191)
    p = network_to_problem(net)
    act = check_identities(p, loaded(p, seed, None))
    # a periodic D counts the forces carried across the box: -sum_s (n_s W) (outer) g_s less
    # what the pair's minimum image adds (zero for a load within the box)
    s, (q, c) = act[0], loaded(p, seed, None)[0]
    shift_virial = am._outer(p.shift * p.box, am.segment_end_forces(s))
    inside = am.image(p, p.points[q.pair_nodes[0]] - c) + c
    straddles = not np.allclose(inside, p.points[q.pair_nodes[0]])
    if not straddles:
        np.testing.assert_allclose(am.boundary_dipole(s, c), -shift_virial, rtol=0,
                                   atol=TOL * scale(s))


def triangular_patch(n=12, kappa=1e-3, box=False):
    """A triangular lattice of unit bonds, ``n`` rows of ``n`` nodes, straight fibres along
    its three directions, the rim pinned."""
    h = np.sqrt(3) / 2
    idx = {}
    pts = []
    for j in range(n):
        for i in range(n):
            idx[i, j] = len(pts)
            pts.append([i + 0.5 * (j % 2), j * h])
    pts = np.array(pts)
    fibres = [[idx[i, j] for i in range(n)] for j in range(n)]
    for di in (0, -1):                       # up-right and up-left lines
        starts = [(i, 0) for i in range(n)] + [(i, j) for j in range(1, n) for i in (0, n - 1)]
        for i0, j0 in starts:
            chain, i, j = [], i0, j0
            while (i, j) in idx:
                chain.append(idx[i, j])
                i, j = i + di + j % 2, j + 1          # odd rows sit half a bond to the right
            if len(chain) >= 2 and not any(set(chain) <= set(f) for f in fibres):
                fibres.append(chain)
    p = Problem.from_fibres(pts, fibres, kappa=kappa)
    deg = np.bincount(p.segments.ravel(), minlength=p.n_nodes)
    p.fix[deg < 6, :2] = True
    return p


def test_affine_lattice_transmits_every_load_exactly():
    """Where the response to a uniform wall strain is affine (a triangular lattice of straight
    fibres), every pair's strain under e = 1 is 1, so A = 1 for every load: the homogeneous
    continuum's value."""
    p = triangular_patch()
    assert np.allclose(p.segment_lengths(), 1.0)
    (iso,) = solve_variants(p, [p.with_loads(prescribed=np.where(p.fix[:, :2], p.points, 0.0))], SOLVER)
    np.testing.assert_allclose(iso.displacement, p.points, atol=1e-12)
    rng = np.random.default_rng(3)
    centre = p.points.mean(axis=0)
    loads = [place_load(p, kind, rng, centre=centre, region=2.0, length=1.5, radius=2.2)
             for kind in KINDS]
    for (q, c), s in zip(loads, check_identities(p, loads)):
        assert abs(am.active_measures(s, c, (1.0, 4.0))["A"] - 1.0) < 1e-10


def test_affine_periodic_lattice_gives_a_one_through_the_box():
    """The periodic D (P less the members' virial) of a pair on the triangular lattice, whose
    response to any box strain is affine: A = 1, for a pair inside and one across the box edge."""
    from test_problem import triangular_lattice
    from femnet.problem.active import add_pairs
    p, box = triangular_lattice(8)
    t = p.segment_vectors()
    across = int(np.nonzero(np.abs(p.shift).sum(axis=1) > 0)[0][0])
    inside = int(np.nonzero(np.abs(p.shift).sum(axis=1) == 0)[0][0])
    for s_idx in (inside, across):
        a, b = p.segments[s_idx]
        q = add_pairs(p, [[a, b]], 1.0)
        c = p.points[a] + 0.5 * t[s_idx]
        check_identities(p, [(q, c)])
        (s,) = solve_variants(p, [q], SOLVER)
        assert abs(am.active_measures(s, c, (0.5, 3.0))["A"] - 1.0) < 1e-10


def test_chord_strains_are_the_a_of_pairs_on_the_chords():
    """One solve under the unit isotropic strain gives every chord's A (Betti): against the
    pair solved on three chords of a disc network."""
    from femnet.network import make_disc_network
    from femnet.problem.active import add_pairs, fibre_chords
    p = network_to_problem(make_disc_network(29.1, R=1.0, seed=6, lam=0.191))
    iso = p.with_loads(prescribed=np.where(p.fix[:, :2], p.points, 0.0))
    length, eps = am.chord_strains(solve_variants(p, [iso], SOLVER)[0], 3, np.zeros(2), 0.3)
    a3, b3, c3 = fibre_chords(p, 3)
    free = ~p.fix[:, 0]
    mid = p.points[a3] + 0.5 * c3
    ok = np.nonzero(free[a3] & free[b3] & (np.hypot(*mid.T) < 0.3))[0][:3]
    assert len(ok) == 3
    for k in ok:
        q = add_pairs(p, [[a3[k], b3[k]]], 1.0)
        (s,) = solve_variants(p, [q], SOLVER)
        A = am.active_measures(s, mid[k], (0.1, 0.5))["A"]
        L = np.linalg.norm(c3[k])
        hit = np.nonzero(np.isclose(length, L, rtol=1e-14))[0]
        assert np.any(np.abs(eps[hit] - A) < 1e-9)
