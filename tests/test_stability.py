"""Stability guarantees: every network solves to 1e-10 with energy balance, or is flagged."""

import numpy as np
import pytest

from femnet.errors import FemnetError, FloppyNetworkError
from femnet.frame.response import solve
from femnet.network import make_disc_network
from femnet.network.disc import _palm_sticks, disc_from_sticks
from femnet.network.sticks import Sticks, find_crossings
from tests.conftest import frame_network

LOADS = [("monopole", {"angle": 0}), ("monopole", {"angle": 90}), ("dipole", {})]


def _checked(sols):
    for s in sols:
        assert np.max(s.info.residual) <= 1e-10
        w = 0.5 * s.load.rhs @ s.x
        if s.load.imposed:   # dipole energy is checked inside solve
            continue
        np.testing.assert_allclose(s.energy, w, rtol=1e-9)


def _near_coincident(offset, seed=3):
    """A stick planted through an existing crossing, ``offset`` away from it."""
    rng = np.random.default_rng(seed)
    s = _palm_sticks(rng.poisson(44 * np.pi * 1.0 ** 2), 1.0, 1.0, rng)
    cr = find_crossings(s)
    r = np.hypot(*cr.xy.T)
    k = np.nonzero((r > 0.1) & (r < 0.3))[0][0]
    phi = rng.random() * np.pi
    t = np.array([np.cos(phi), np.sin(phi)])
    centre = cr.xy[k] + offset * np.array([-t[1], t[0]])
    sticks = Sticks(np.vstack([s.centres, centre]), np.append(s.angles, phi), 1.0)
    n = len(s)
    return sticks, (n - 2, n - 1)


@pytest.mark.parametrize("offset", [1e-9, 1e-7, 1e-5])
def test_near_coincident_crossings_are_contracted_and_solve(offset):
    sticks, origin = _near_coincident(offset)
    l_c = 1 / 29.1
    kw = dict(l_b=2e-4, kappa=4e-8, lam=0.19, mu=1.0)
    net = disc_from_sticks(sticks, 0.5, origin, min_length=1e-3 * l_c, rng=None, **kw)
    assert net.n_contracted >= 1
    assert net.segment_lengths().min() >= 1e-3 * l_c
    _checked(solve(net, LOADS))
    # without contraction the same geometry has segments ~offset long: solved
    # to 1e-10 or refused, never a quiet bad answer
    raw = disc_from_sticks(sticks, 0.5, origin, min_length=0.0, rng=None, **kw)
    assert raw.segment_lengths().min() < 10 * offset
    try:
        _checked(solve(raw, LOADS))
    except FemnetError:
        pass


@pytest.mark.parametrize("l_b", [1e-6, 1e-4, 1e-2, 1.0])
def test_bending_stiffness_range(l_b):
    net = make_disc_network(29.1, 0.5, seed=1, l_b=l_b)
    _checked(solve(net, LOADS))


def test_near_threshold_networks_solve_or_are_refused():
    outcomes = {"ok": 0, "refused": 0}
    for seed in range(6):
        try:
            net = make_disc_network(6.5, 1.5, seed=seed, lam=0.2)
            _checked(solve(net, LOADS))
            outcomes["ok"] += 1
        except FemnetError:
            outcomes["refused"] += 1
    assert outcomes["ok"] + outcomes["refused"] == 6 and outcomes["ok"] > 0


def test_floppy_appendage_on_a_rigid_network_is_flagged():
    """A random rigid network plus a three-bar linkage hanging between two of
    its crosslinks: every filament of the linkage has two constraint points, so
    pruning keeps it, and the solver must report the mechanism."""
    net = make_disc_network(29.1, 0.6, seed=2, lam=0.191)
    free = np.nonzero(~net.boundary)[0]
    a, b = free[np.argsort(np.hypot(*net.points[free].T))[[5, 9]]]
    pa, pb = net.points[a], net.points[b]
    off = np.array([-(pb - pa)[1], (pb - pa)[0]])
    p1, p2 = pa + 0.7 * off, pb + 0.7 * off
    pts = np.vstack([net.points, p1, p2])
    n = net.n_nodes
    extra = np.array([[a, n], [n, n + 1], [n + 1, b]])
    ang = [np.arctan2(*(q - p)[::-1]) for p, q in ((pa, p1), (p1, p2), (p2, pb))]
    nf = net.filament_angle.size
    from dataclasses import replace
    floppy = replace(net, points=pts, segments=np.vstack([net.segments, extra]),
                     filament=np.concatenate([net.filament, nf + np.arange(3)]),
                     boundary=np.concatenate([net.boundary, [False, False]]),
                     filament_angle=np.concatenate([net.filament_angle, ang]))
    _checked(solve(net, LOADS))
    with pytest.raises(FloppyNetworkError):
        solve(floppy, LOADS)


def test_isolated_mechanism_fails_loudly():
    pts = [[0, 0], [0, 1], [1, 1], [1, 0]]
    net = frame_network(pts, [[0, 1], [1, 2], [2, 3]], pinned=[0, 3], kappa=1e-6, origin=1)
    for solver in ("cholmod", "superlu"):
        with pytest.raises(FloppyNetworkError):
            solve(net, [("monopole", {"angle": 0})], solver=solver)


def test_extended_precision_refinement_rescues_a_stalled_solve():
    """Assembled (CSR) periodic stiffness at lambda/L = 0.191: double-precision
    residuals stall above 1e-10 (cancellation between elements' large entries);
    the extended-precision passes reach it.  The element form (the default
    everywhere) gets there directly."""
    from femnet.bulk.strain import UNIT_STRAINS, imposed_displacements, strain_rhs
    from femnet.bulk.tensor import pin_one_per_cluster
    from femnet.frame.assembly import element_system
    from femnet.frame.dofs import make_dofs
    from femnet.network.periodic import make_periodic_network
    from femnet.solvers import make_solver
    net = pin_one_per_cluster(make_periodic_network(29.1, 3.0, 1, lam=0.191, min_segment=1e-4))
    dofs = make_dofs(net)
    system = element_system(net, dofs)
    B = strain_rhs(system.Ke, system.edofs, imposed_displacements(net, UNIT_STRAINS), dofs.n_dof)
    X1, i1 = make_solver(system.csr(), ("cholmod", {"max_refine": 2})).solve(B)
    assert i1.refinements > 3 and np.max(i1.residual) <= 1e-10
    X2, i2 = make_solver(system, ("cholmod", {"max_refine": 2})).solve(B)
    assert i2.refinements <= 3 and np.max(i2.residual) <= 1e-10
    # each solves its own matrix to 1e-10; the assembled one differs from the
    # element sum by the rounding of assembly, which moves the solution ~1e-8
    E = X1 - X2
    assert np.sqrt(np.sum(E * (system @ E)) / np.sum(X2 * (system @ X2))) <= 1e-7
