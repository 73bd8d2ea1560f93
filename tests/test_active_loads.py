"""Active loads: force pairs, cells, inclusions (problem files, Python API, generators)."""

import numpy as np
import pytest

from femnet.errors import FemnetError
from femnet.io.problemfile import problem_from_dict, problem_to_dict
from femnet.problem import Problem, solve
from femnet.problem.active import (KINDS, add_cell, add_inclusion, add_pairs, cell_pairs,
                                   inclusion_nodes, place_load)


def bar(n=6, L=2.0, mu=7.0, kappa=0.3):
    """A straight fibre along x of ``n`` segments, clamped at node 0."""
    p = Problem.from_fibres([[L * i / n, 0.0] for i in range(n + 1)], [list(range(n + 1))],
                            mu=mu, kappa=kappa)
    p.fix[0] = True
    return p


def grid(n=10, h=0.1, kappa=1e-3, box=False):
    """A square grid of straight row and column fibres, hinged crosslinks; the edge
    nodes pinned (or, with ``box``, periodic closed fibres)."""
    ij = np.arange((n + 1) ** 2).reshape(n + 1, n + 1) if not box else np.arange(n * n).reshape(n, n)
    m = ij.shape[0]
    x, y = np.meshgrid(np.arange(m) * h, np.arange(m) * h, indexing="ij")
    pts = np.column_stack([x.ravel(), y.ravel()])
    if not box:
        fibres = [list(ij[i]) for i in range(m)] + [list(ij[:, j]) for j in range(m)]
        p = Problem.from_fibres(pts, fibres, kappa=kappa)
        edge = (x.ravel() == 0) | (y.ravel() == 0) | np.isclose(x.ravel(), n * h) | \
            np.isclose(y.ravel(), n * h)
        p.fix[edge, :2] = True
        return p
    fibres = [list(ij[i]) + [ij[i, 0]] for i in range(m)] + [list(ij[:, j]) + [ij[0, j]] for j in range(m)]
    shifts = [[[0, 0]] * (m - 1) + [[0, 1]] for _ in range(m)] + [[[0, 0]] * (m - 1) + [[1, 0]]
                                                                    for _ in range(m)]
    return Problem.from_fibres(pts, fibres, kappa=kappa, box=[m * h, m * h], shifts=shifts)


@pytest.mark.parametrize("F", [0.3, -0.3])
def test_pair_on_a_clamped_bar_compresses_only_its_span(F):
    p = add_pairs(bar(), [[2, 5]], F)
    s = solve(p)
    l = 2.0 / 6
    np.testing.assert_allclose(s.axial_force, [0, 0, -F, -F, -F, 0], atol=1e-12)
    du = s.displacement[5, 0] - s.displacement[2, 0]
    assert np.isclose(du, -F * 3 * l / 7.0, rtol=1e-12)
    np.testing.assert_allclose(s.displacement[:, 1], 0.0, atol=1e-14)
    np.testing.assert_allclose(s.applied_force[[2, 5], 0], [F, -F], rtol=1e-15)
    assert s.load.active is not None and s.load.active.pair_nodes.tolist() == [[2, 5]]
    assert s.load.description["pairs"] == 1


def test_pair_is_the_equal_and_opposite_nodal_forces():
    p = grid(8, 0.125)
    i, j = 30, 52
    d = p.points[j] - p.points[i]
    f = np.zeros_like(p.force)
    f[i], f[j] = 0.4 * d / np.linalg.norm(d), -0.4 * d / np.linalg.norm(d)
    a, b = solve(add_pairs(p, [[i, j]], 0.4)), solve(p.with_loads(force=f))
    np.testing.assert_allclose(a.displacement, b.displacement, rtol=0, atol=1e-14 * np.abs(b.displacement).max())
    np.testing.assert_allclose(a.applied_force, f, atol=1e-16)


def test_periodic_pair_acts_along_the_minimum_image():
    p = grid(10, 0.1, box=True)
    i, j = 0 * 10 + 3, 9 * 10 + 3          # x = 0 and x = 0.9: one spacing apart through the edge
    s = solve(add_pairs(p, [[i, j]], 1.0))
    np.testing.assert_allclose(s.applied_force[i], [-1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(s.applied_force[j], [1.0, 0.0], atol=1e-15)
    # the pair compresses the one segment between them through the image
    seg = np.nonzero(np.all(np.sort(p.segments, axis=1) == sorted((i, j)), axis=1))[0]
    assert len(seg) == 1 and s.axial_force[seg[0]] < 0


def test_cell_pairs_are_the_nodes_nearest_the_diameter_ends():
    p = add_cell(grid(10, 0.1), centre=(0.52, 0.47), radius=0.23, pairs=3, angle=10.0, force=0.5)
    nodes, force, cell = cell_pairs(p)
    free = np.nonzero(~p.fix[:, 0])[0]
    for k in range(3):
        phi = np.deg2rad(10.0 + 60.0 * k)
        e = 0.23 * np.array([np.cos(phi), np.sin(phi)])
        for end, target in enumerate((np.array([0.52, 0.47]) + e, np.array([0.52, 0.47]) - e)):
            dist = [np.hypot(*(p.points[q] - target)) for q in free]
            assert nodes[k, end] == free[int(np.argmin(dist))]
    assert force.tolist() == [0.5] * 3 and cell.tolist() == [0] * 3
    s = solve(p)
    np.testing.assert_allclose(s.applied_force.sum(axis=0), 0.0, atol=1e-15)


def test_inclusion_pulls_inwards_with_no_net_force():
    p = add_inclusion(grid(10, 0.1), centre=(0.5, 0.5), radius=0.25, force=0.2)
    nodes, group = inclusion_nodes(p)
    r = np.hypot(*(p.points - 0.5).T)
    assert set(nodes.tolist()) == set(np.nonzero((r < 0.25) & ~p.fix[:, 0])[0].tolist())
    s = solve(p)
    f = s.applied_force[nodes]
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-15)
    # a centred inclusion on the grid is symmetric: no mean to remove, forces exactly radial
    unit = np.divide(0.5 - p.points[nodes], r[nodes, None], out=np.zeros((len(nodes), 2)),
                     where=r[nodes, None] > 0)
    np.testing.assert_allclose(f, 0.2 * unit, atol=1e-15)
    # off centre: the radial pulls less their mean
    q = add_inclusion(grid(10, 0.1), centre=(0.43, 0.58), radius=0.2, force=0.2)
    nq, _ = inclusion_nodes(q)
    d = np.array([0.43, 0.58]) - q.points[nq]
    raw = 0.2 * d / np.linalg.norm(d, axis=1)[:, None]
    np.testing.assert_allclose(solve(q).applied_force[nq], raw - raw.mean(axis=0), atol=1e-15)


def test_inclusion_by_displacement_moves_its_nodes_and_is_held_by_the_wall():
    p = add_inclusion(grid(10, 0.1), centre=(0.5, 0.5), radius=0.25, contraction=0.01)
    nodes, _ = inclusion_nodes(p)
    s = solve(p)
    np.testing.assert_allclose(s.displacement[nodes], -0.01 * (p.points[nodes] - 0.5), atol=1e-16)
    wall = p.fix[:, 0]
    assert np.abs(s.reaction[nodes]).max() > 0
    np.testing.assert_allclose(s.reaction[wall].sum(0), -s.reaction[nodes].sum(0), atol=1e-15)
    assert np.abs(s.applied_force).max() == 0


def test_problem_file_round_trip_keeps_every_active_load(tmp_path):
    p = grid(10, 0.1)
    p = add_pairs(p, [[20, 31], [40, 62]], [0.5, -0.25])
    p = add_cell(p, (0.5, 0.5), 0.3, pairs=4, angle=12.5, force=0.1)
    p = add_inclusion(p, (0.3, 0.7), 0.15, force=-0.05)
    p = add_inclusion(p, (0.7, 0.3), 0.12, contraction=0.02)
    p.write(tmp_path / "p.json")
    q = Problem.read(tmp_path / "p.json")
    for k in ("pair_nodes", "pair_force", "cell_centre", "cell_radius", "cell_angle", "cell_force",
              "cell_pairs", "inclusion_centre", "inclusion_radius", "inclusion_value",
              "inclusion_imposed"):
        a, b = getattr(p, k), getattr(q, k)
        assert a.dtype.kind == b.dtype.kind and np.array_equal(a, b), k
    q.metadata = {}
    assert problem_to_dict(q) == problem_to_dict(p)
    sp, sq = solve(p), solve(q)
    assert np.array_equal(sp.displacement, sq.displacement)
    doc = problem_to_dict(p)
    assert doc["pairs"][1] == {"nodes": [40, 62], "force": -0.25}
    assert doc["inclusions"][1] == {"centre": [0.7, 0.3], "radius": 0.12, "contraction": 0.02}


def test_round_trip_periodic_and_3d():
    p = add_pairs(grid(8, 0.125, box=True), [[0, 7]], 1.0)
    p = add_inclusion(p, (0.05, 0.05), 0.2, force=0.1)
    q = problem_from_dict(problem_to_dict(p))
    assert np.array_equal(q.pair_nodes, p.pair_nodes)
    assert np.array_equal(solve(p).displacement, solve(q).displacement)
    doc = {"femnet_problem": 1, "dim": 3, "nodes": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1]],
           "material": {"kappa": 0.1}, "fibres": [{"nodes": [0, 1, 2, 3]}],
           "supports": [{"node": 0, "fix": ["x", "y", "z", "theta"]}],
           "pairs": [{"nodes": [1, 3], "force": 0.2}],
           "inclusions": [{"centre": [1, 1, 0.5], "radius": 0.6, "force": 0.1}]}
    r = problem_from_dict(doc)
    assert problem_to_dict(r)["pairs"] == doc["pairs"]
    assert problem_to_dict(r)["inclusions"] == doc["inclusions"]
    s = solve(r)
    np.testing.assert_allclose(s.applied_force.sum(axis=0), 0.0, atol=1e-15)
    np.testing.assert_allclose(s.applied_force[1], 0.2 * np.array([0, 1, 1]) / np.sqrt(2), atol=1e-15)


def _doc(**extra):
    return {"femnet_problem": 1, "nodes": [[0, 0], [1, 0], [2, 0]], "material": {"kappa": 1},
            "fibres": [{"nodes": [0, 1, 2]}], "supports": [{"node": 0, "fix": ["x", "y", "theta"]}],
            **extra}


BAD = [
    (_doc(pairs=[{"nodes": [1, 1], "force": 1}]), r"pairs\[0\]\.nodes: both ends are node 1"),
    (_doc(pairs=[{"nodes": [1, 5], "force": 1}]), r"pairs\[0\]\.nodes\[1\]: node 5 out of range"),
    (_doc(pairs=[{"nodes": [1, 2]}]), r"pairs\[0\]: missing key 'force'"),
    (_doc(pairs=[{"nodes": [1, 2], "force": float("nan")}]), r"pairs\[0\]\.force: expected a finite"),
    (_doc(pairs=[{"nodes": [1], "force": 1}]), r"pairs\[0\]\.nodes: expected a pair"),
    (_doc(pairs=[{"nodes": [1, 2], "force": 1, "follow": True}]), r"pairs\[0\]: unknown key 'follow'"),
    (_doc(cells=[{"centre": [1, 0], "radius": 0, "force": 1}]), r"cells\[0\]\.radius: must be positive"),
    (_doc(cells=[{"centre": [1, 0], "radius": 1, "force": 1, "pairs": 0}]), r"cells\[0\]\.pairs: expected an integer"),
    (_doc(cells=[{"centre": [1, 0], "radius": 1}]), r"cells\[0\]: missing key 'force'"),
    (_doc(inclusions=[{"centre": [1, 0], "radius": 1}]), r"inclusions\[0\]: needs one of 'force'"),
    (_doc(inclusions=[{"centre": [1, 0], "radius": 1, "force": 1, "contraction": 0.1}]),
     r"inclusions\[0\]: needs one of"),
    (_doc(inclusions=[{"centre": [1], "radius": 1, "force": 1}]), r"inclusions\[0\]\.centre: expected a pair"),
]


@pytest.mark.parametrize("doc,msg", BAD)
def test_malformed_active_entries_name_the_field(doc, msg):
    with pytest.raises(FemnetError, match=msg):
        problem_from_dict(doc, "bad.json")


def test_cells_are_2d_and_loads_need_their_nodes():
    doc = {"femnet_problem": 1, "dim": 3, "nodes": [[0, 0, 0], [1, 0, 0]], "material": {"kappa": 1},
           "fibres": [{"nodes": [0, 1]}], "cells": [{"centre": [0, 0], "radius": 1, "force": 1}]}
    with pytest.raises(FemnetError, match="cells: cells are 2D loads"):
        problem_from_dict(doc, "bad.json")
    p = grid(6, 0.2)
    with pytest.raises(FemnetError, match=r"inclusions\[0\]: no free node within radius 0.01"):
        solve(add_inclusion(p, (0.5, 0.5), 0.01, force=1.0))
    with pytest.raises(FemnetError, match=r"inclusions\[0\]: one free node within radius 0.05"):
        solve(add_inclusion(p, (0.41, 0.41), 0.05, force=1.0))
    with pytest.raises(FemnetError, match=r"cells\[0\]: pair 0: both ends are node"):
        solve(add_cell(p, (0.6, 0.6), 0.01, pairs=2))
    with pytest.raises(FemnetError, match="nodes\\[0\\]: both ends"):
        add_pairs(p, [[3, 3]], 1.0)
    with pytest.raises(FemnetError, match="exactly one of force and contraction"):
        add_inclusion(p, (0.5, 0.5), 0.3)


def test_scaled_problem_gets_the_scaled_answer():
    """Lengths x s, moduli mu x t and kappa x t s^2, forces x f: displacements x s f / t
    (solved in its own units beyond 2^64, exactly as the unit problem)."""
    base = grid(8, 0.125)
    base = add_pairs(base, [[20, 41]], 0.3)
    base = add_cell(base, (0.5, 0.5), 0.3, pairs=3, angle=5.0, force=0.2)
    base = add_inclusion(base, (0.4, 0.6), 0.2, force=0.1)
    s, t, f = 2.0 ** 90, 2.0 ** -70, 2.0 ** 75
    big = Problem.from_fibres(base.points * s, [base.fibre_nodes(k) for k in range(base.n_fibres)],
                              mu=base.fibre_mu * t, kappa=base.fibre_kappa * t * s * s)
    big.fix = base.fix.copy()
    big = add_pairs(big, base.pair_nodes, base.pair_force * f)
    big = add_cell(big, base.cell_centre[0] * s, base.cell_radius[0] * s, 3, 5.0, 0.2 * f)
    big = add_inclusion(big, base.inclusion_centre[0] * s, 0.2 * s, force=0.1 * f)
    a, b = solve(base), solve(big)
    np.testing.assert_allclose(b.displacement, a.displacement * s * f / t, rtol=1e-12,
                               atol=1e-12 * np.abs(a.displacement).max() * s * f / t)
    np.testing.assert_allclose(b.load.active.pair_force, a.load.active.pair_force * f, rtol=1e-15)
    np.testing.assert_allclose(b.load.active.radial_centre, a.load.active.radial_centre * s, rtol=1e-15)
    c = solve(add_inclusion(grid(8, 0.125), (0.5, 0.5), 0.3, contraction=0.01))
    big2 = Problem.from_fibres(base.points * s, [base.fibre_nodes(k) for k in range(base.n_fibres)],
                               mu=base.fibre_mu * t, kappa=base.fibre_kappa * t * s * s)
    big2.fix = base.fix.copy()
    d = solve(add_inclusion(big2, (0.5 * s, 0.5 * s), 0.3 * s, contraction=0.01))
    np.testing.assert_allclose(d.displacement, c.displacement * s, rtol=1e-12,
                               atol=1e-12 * np.abs(c.displacement).max() * s)


def test_contraction_maps_pairs_and_refuses_merging_them():
    p = Problem.from_fibres([[0, 0], [1, 0], [1 + 1e-6, 0], [2, 0]], [[0, 1, 2, 3]], kappa=0.1)
    p.fix[0] = True
    s = solve(add_pairs(p, [[0, 2]], 0.5), min_length=1e-3)
    np.testing.assert_allclose(s.axial_force[0], -0.5, rtol=1e-12)
    assert s.load.active.pair_nodes.tolist() == [[0, 1]]        # node 2 merged into node 1
    with pytest.raises(FemnetError, match="merges the two nodes of pair 0"):
        solve(add_pairs(p, [[1, 2]], 0.5), min_length=1e-3)


def test_placement_is_reproducible_and_of_its_kind():
    from femnet.network import make_disc_network
    from femnet.problem.convert import network_to_problem
    p = network_to_problem(make_disc_network(20, R=1.0, seed=2, lam=0.191))
    free = ~p.fix[:, 0]
    for kind in KINDS:
        q1, c1 = place_load(p, kind, np.random.default_rng(7), region=0.25, length=0.05, radius=0.1)
        q2, c2 = place_load(p, kind, np.random.default_rng(7), region=0.25, length=0.05, radius=0.1)
        assert np.array_equal(c1, c2) and problem_to_dict(q1) == problem_to_dict(q2)
        q3, c3 = place_load(p, kind, np.random.default_rng(8), region=0.25, length=0.05, radius=0.1)
        assert not np.array_equal(c1, c3)
        assert np.hypot(*c1) < 0.25 + (0.05 if kind == "random" else 0)
    q, c = place_load(p, "bond", np.random.default_rng(3), region=0.3)
    (i, j), = q.pair_nodes
    s = np.nonzero((p.segments[:, 0] == i) & (p.segments[:, 1] == j))[0]
    assert len(s) == 1 and free[i] and free[j]
    np.testing.assert_allclose(c, 0.5 * (p.points[i] + p.points[j]))
    q, c = place_load(p, "cross", np.random.default_rng(3), region=0.3, span=3)
    (i, j), = q.pair_nodes
    s = np.nonzero(p.segments[:, 0] == i)[0]
    s = s[p.segments[s + 2, 1] == j]
    assert len(s) == 1 and len(set(p.filament[s[0]:s[0] + 3])) == 1
    q, c = place_load(p, "random", np.random.default_rng(3), region=0.3, length=0.1, force=-1.0)
    (i, j), = q.pair_nodes
    assert i != j and q.pair_force[0] == -1.0 and free[i] and free[j]
    q, c = place_load(p, "cell", np.random.default_rng(3), region=0.3, pairs=5, radius=0.1)
    assert q.cell_pairs.tolist() == [5] and 0 <= q.cell_angle[0] < 36
    with pytest.raises(FemnetError, match="unknown load kind"):
        place_load(p, "motor", np.random.default_rng(0))
