"""Frame model on random networks: condensation, reciprocity, energy, solvers, stability."""

import numpy as np
import pytest

from femnet.errors import FloppyNetworkError
from femnet.frame import assemble, dipole_load, make_dofs
from femnet.frame.energy import midpoint_displacement, nodal_displacement
from femnet.frame.response import solve
from femnet.network import make_disc_network
from femnet.solvers import make_solver
from tests.conftest import frame_network

LOADS = [("monopole", {"angle": 0}), ("monopole", {"angle": 90}), ("dipole", {})]


def test_condensed_equals_explicit_midpoints():
    # a 1e-2 l_c contraction threshold keeps the condition number ~1e10, so
    # that roundoff (not the model) stays far below the 1e-10 being tested
    ref_net = make_disc_network(29.1, 1.0, seed=11, lam=0.191, min_segment=1e-2)
    cond = solve(ref_net, LOADS)
    expl = solve(ref_net, LOADS, midpoints=True)
    rel = lambda a, b: np.linalg.norm(a - b) / np.linalg.norm(b)
    for c, e in zip(cond, expl):
        assert rel(c.displacement, e.displacement) < 1e-10
        np.testing.assert_allclose(c.energy, e.energy, rtol=1e-10)
        np.testing.assert_allclose(c.stretch_energy.sum(), e.stretch_energy.sum(), rtol=1e-9)
        # the recovered midpoints are the explicit midpoint dofs
        mc = midpoint_displacement(ref_net, c.dofs, c.x, c.load)
        me = midpoint_displacement(ref_net, e.dofs, e.x, e.load)
        assert rel(mc, me) < 1e-10


def test_maxwell_betti_reciprocity(ref_net):
    rng = np.random.default_rng(2)
    dofs = make_dofs(ref_net)
    K = assemble(ref_net, dofs)
    free = np.nonzero(~ref_net.boundary)[0]
    i, j = rng.choice(free, 2, replace=False)
    fi, fj = rng.normal(size=2), rng.normal(size=2)
    B = np.zeros((dofs.n_dof, 2))
    B[dofs.trans[i], 0] = fi
    B[dofs.trans[j], 1] = fj
    X, _ = make_solver(K).solve(B)
    ui = nodal_displacement(ref_net, dofs, X[:, 0])
    uj = nodal_displacement(ref_net, dofs, X[:, 1])
    w_ij, w_ji = fj @ ui[j], fi @ uj[i]
    assert abs(w_ij - w_ji) < 1e-9 * abs(w_ij)


def test_energy_balance_and_force_angle_linearity(ref_net):
    sols = solve(ref_net, LOADS + [("monopole", {"angle": 37.0})])
    for s in sols[:2] + sols[3:]:
        w = 0.5 * s.load.force.ravel() @ s.displacement.ravel()
        np.testing.assert_allclose(s.energy, w, rtol=1e-10)
    a = np.deg2rad(37.0)
    combo = np.cos(a) * sols[0].displacement + np.sin(a) * sols[1].displacement
    assert np.abs(combo - sols[3].displacement).max() < 1e-10 * np.abs(combo).max()
    # dipole: E = 1/2 (u + d0)^T K (u + d0) over the whole frame, from first principles
    d = sols[2]
    dofs = d.dofs
    K = assemble(ref_net, dofs)
    Ke, ed = d.system.Ke, d.system.edofs
    idx = np.fromiter(d.load.imposed, int)
    d0 = np.array(list(d.load.imposed.values()))
    direct = 0.5 * d.x @ (K @ d.x) + np.einsum("ei,eij,ej->", d0, Ke[idx], d0) * 0.5
    ue = np.where(ed[idx] >= 0, d.x[np.maximum(ed[idx], 0)], 0)
    direct += np.einsum("ei,eij,ej->", d0, Ke[idx], ue)
    np.testing.assert_allclose(d.energy, direct, rtol=1e-10)
    # the dipole is self-equilibrated: no net force on the frame
    assert abs(d.load.rhs[dofs.trans[~ref_net.boundary, 0]].sum()) < 1e-12


def test_dipole_shifts_only_the_first_filament(ref_net):
    dofs = make_dofs(ref_net)
    ld = dipole_load(ref_net, dofs)
    segs = np.fromiter(ld.imposed, int)
    assert 1 <= len(segs) <= 2
    assert np.all(ref_net.filament[segs] == ref_net.origin_filaments[0])
    assert np.all(np.any(ref_net.segments[segs] == ref_net.origin, axis=1))


@pytest.mark.parametrize("lam", [0.089, 0.191, 0.412])
def test_reference_networks_solve_to_1e10(lam):
    net = make_disc_network(29.1, 1.0, seed=7, lam=lam)
    for s in solve(net, LOADS):
        assert np.max(s.info.residual) <= 1e-10


@pytest.mark.parametrize("method", ["cholmod", "cholespy", "superlu", "amg"])
def test_solvers_agree(method):
    if method == "cholespy":
        pytest.importorskip("cholespy")
    net = make_disc_network(15.0, 0.5, seed=4, lam=0.2)
    ref = solve(net, LOADS, solver="superlu")
    opts = {"maxiter": 20000} if method == "amg" else {}
    got = solve(net, LOADS, solver=(method, opts))
    for r, g in zip(ref, got):
        assert np.max(g.info.residual) <= 1e-10
        assert np.abs(r.displacement - g.displacement).max() < 1e-7 * np.abs(r.displacement).max()


def test_floppy_linkage_is_detected():
    """Three hinged bars between two pinned points: a one-dof mechanism that
    survives pruning (every filament has two constraint points)."""
    pts = [[0, 0], [0, 1], [1, 1], [1, 0]]
    net = frame_network(pts, [[0, 1], [1, 2], [2, 3]], pinned=[0, 3], kappa=1e-2, origin=1)
    with pytest.raises(FloppyNetworkError):
        solve(net, [("monopole", {"angle": 0})])
    # bracing it with a diagonal filament makes it rigid
    braced = frame_network(pts, [[0, 1], [1, 2], [2, 3], [0, 2]], pinned=[0, 3],
                           kappa=1e-2, origin=1)
    (s,) = solve(braced, [("monopole", {"angle": 0})])
    assert np.max(s.info.residual) <= 1e-10


def test_ultrashort_segments_never_give_a_silent_bad_answer():
    """With contraction switched off, near-coincident crossings either still
    solve to 1e-10 or are refused: never a quiet inaccurate answer."""
    from femnet.errors import IllConditionedError
    for seed in range(3):
        net = make_disc_network(29.1, 1.0, seed=seed, lam=0.191, min_segment=0.0)
        try:
            sols = solve(net, LOADS)
        except IllConditionedError:
            continue
        assert max(np.max(s.info.residual) for s in sols) <= 1e-10
