"""Periodic networks: wrapping across the box, winding detection, lattices."""

import numpy as np
import pytest

from femnet.errors import FemnetError
from femnet.network.periodic import (
    make_periodic_network, periodic_lattice, unwrap, wrapping_rank)


@pytest.fixture(scope="module")
def net():
    return make_periodic_network(15.0, 2.5, 3, lam=0.191)


def test_segments_follow_filaments_across_edges(net):
    v = net.segment_vectors()
    t = np.column_stack([np.cos(net.filament_angle[net.filament]),
                         np.sin(net.filament_angle[net.filament])])
    l = np.hypot(*v.T)
    assert np.all(l > 0) and np.all(l <= net.L + 1e-12)
    # parallel to the filament and oriented along +t (contraction moves ends by < min_segment)
    assert np.max(np.abs(v[:, 0] * t[:, 1] - v[:, 1] * t[:, 0])) < 10 * net.min_segment + 1e-12
    assert np.all(np.einsum("ij,ij->i", v, t) > 0)
    # filaments do wrap: some segments cross the box edge
    assert np.any(net.shift != 0)
    assert np.all((net.points >= 0) & (net.points <= net.box))
    assert not net.boundary.any() and net.origin == -1


def test_kept_cluster_wraps_both_directions(net):
    _, w, lab = unwrap(net.points, net.segments[:, 0], net.segments[:, 1], net.box)
    rank = wrapping_rank(w, lab[net.segments[:, 0]], lab.max() + 1)
    assert rank.max() == 2
    assert np.all(rank[np.unique(lab[net.segments[:, 0]])] == 2)


def test_unwrap_simple_cycles():
    box = np.array([3.0, 3.0])
    # a ring along x (wraps in x), then a second ring along y through node 0
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.0, 1.0], [0.0, 2.0]])
    a = np.array([0, 1, 2])
    b = np.array([1, 2, 0])
    u, w, lab = unwrap(xy, a, b, box)
    assert wrapping_rank(w, lab[a], lab.max() + 1)[lab[0]] == 1
    assert np.abs(w).sum() == 1
    a2, b2 = np.concatenate([a, [0, 3, 4]]), np.concatenate([b, [3, 4, 0]])
    _, w2, lab2 = unwrap(xy, a2, b2, box)
    assert wrapping_rank(w2, lab2[a2], lab2.max() + 1)[lab2[0]] == 2
    # a finite triangle does not wrap
    xy3 = np.array([[0.2, 0.2], [0.8, 0.2], [0.5, 0.9]])
    _, w3, lab3 = unwrap(xy3, [0, 1, 2], [1, 2, 0], box)
    assert wrapping_rank(w3, lab3[[0, 1, 2]], 1)[0] == 0


def test_reproducible_and_wrap_any_keeps_more():
    a = make_periodic_network(8.0, 2.5, 11, lam=0.2)
    b = make_periodic_network(8.0, 2.5, 11, lam=0.2)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.shift, b.shift)
    c = make_periodic_network(8.0, 2.5, 11, lam=0.2, wrap="any")
    assert c.n_segments >= a.n_segments


def test_below_threshold_and_bad_input():
    from femnet.errors import NoSpanningClusterError
    with pytest.raises(NoSpanningClusterError, match="no cluster wraps"):
        make_periodic_network(4.0, 2.5, 0, lam=0.2)
    with pytest.raises(FemnetError, match="exceed 2 L") as bad:
        make_periodic_network(20.0, 1.5, 0, lam=0.2)
    assert not isinstance(bad.value, NoSpanningClusterError)     # bad input is not an outcome
    with pytest.raises(FemnetError):
        make_periodic_network(20.0, 3, 0, lam=0.2, wrap="x")


def test_lattices_geometry():
    sq = periodic_lattice(4, (4.0, 4.0), (0, 90))
    assert sq.n_nodes == 16 and sq.n_segments == 32
    assert np.allclose(sq.segment_lengths(), 1.0)
    tri = periodic_lattice(4, (4.0, 2 * np.sqrt(3)), (0, 60, 120))
    assert tri.n_nodes == 16 and tri.n_segments == 48
    assert np.allclose(tri.segment_lengths(), 1.0)
    # every node has 6 segment ends
    assert np.all(np.bincount(tri.segments.ravel(), minlength=16) == 6)
