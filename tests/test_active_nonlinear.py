"""Active loads in the geometrically nonlinear solve: follower pairs and inclusion pulls
in the corotational frame, their small-load limit, closed forms and the virial identity
in the current configuration."""

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from femnet.analysis import active as am
from femnet.io.problemfile import problem_from_dict
from femnet.network import make_disc_network
from femnet.nonlinear.corotational import FollowerForces, Frame
from femnet.nonlinear.newton import NewtonOptions
from femnet.nonlinear.problem import solve_problem_nonlinear, solve_problem_path
from femnet.nonlinear.segments import subdivide
from femnet.problem import solve
from femnet.problem.active import add_cell, add_inclusion, add_pairs, place_load
from femnet.problem.convert import network_to_problem


def random_frame(seed=3):
    """Six random elements with springs, imposed end displacements, dead loads, three
    pairs (one end supported and moved) and two groups of radial pulls (one node
    supported and moved), contractile and extensile."""
    rng = np.random.default_rng(seed)
    e = 6
    nd = 6 * e
    pd0 = np.zeros((3, 4))
    pd0[1, 2:] = [0.3, -0.2]
    rd0 = np.zeros((5, 2))
    rd0[4] = [0.1, 0.2]
    fol = FollowerForces([[0, 1, 9, 10], [3, 4, -1, -1], [12, 13, 18, 19]], rng.standard_normal((3, 2)),
                         [0.7, -0.4, 1.1], pd0, [[21, 22], [24, 25], [27, 28], [30, 31], [-1, -1]],
                         rng.standard_normal((5, 2)), [0, 0, 1, 1, 1], [0.5, -0.8], rd0)
    fr = Frame(rng.standard_normal((e, 2)), np.arange(nd).reshape(e, 6), rng.uniform(0.5, 2, e),
               rng.uniform(0.01, 0.1, e), nd, d0=0.1 * rng.standard_normal((e, 6)),
               f=0.1 * rng.standard_normal(nd), spring_dofs=[[2, 5], [8, -1]], spring_k=[0.3, 0.7],
               follow=fol)
    return fr, 0.3 * rng.standard_normal(nd)


def test_follower_forces_are_the_gradient_of_their_potential_and_the_tangent_its_hessian():
    fr, x = random_frame()
    lam, h = 0.8, 1e-6
    R, st = fr.residual(x, lam)
    K = fr.tangent(st).csr().toarray()
    I = np.eye(fr.n_dof)
    grad = np.array([(fr.energy(x + h * u, lam)[0] - fr.energy(x - h * u, lam)[0]) / (2 * h) for u in I])
    jac = np.array([(fr.residual(x + h * u, lam)[0] - fr.residual(x - h * u, lam)[0]) / (2 * h) for u in I]).T
    assert np.abs(grad - R).max() < 1e-8 * np.abs(R).max()
    assert np.abs(jac - K).max() < 1e-8 * np.abs(K).max()
    assert np.abs(K - K.T).max() < 1e-14 * np.abs(K).max()
    # the load rate -dR/dlam and the power dW/dlam (W = W_int + lam Phi) at fixed dofs
    dR = (fr.residual(x, lam + h)[0] - fr.residual(x, lam - h)[0]) / (2 * h)
    assert np.abs(-dR - fr.load_rate(st)).max() < 1e-8 * np.abs(dR).max()

    def W(lam):
        return fr.energy(x, lam)[0] + lam * fr.f @ x
    assert abs((W(lam + h) - W(lam - h)) / (2 * h) - fr.load_power(st)) < 1e-8 * abs(fr.load_power(st))
    # the follower terms are no material: the material diagonal is that of the elements
    for clip in (False, True):
        np.testing.assert_array_equal(fr.material_diagonal(fr.tangent(st, clip=clip)),
                                      fr.tangent(st, material_only=True).diagonal())
    # a group of pulls exerts no net force, in any configuration
    _, gr = fr.follow.gradients(st.follow)
    assert np.abs(gr[:2].sum(axis=0)).max() < 1e-15 and np.abs(gr[2:].sum(axis=0)).max() < 1e-15


def test_mean_subtracted_pull_towards_a_fixed_centre_is_not_conservative():
    """Why the group's centre moves with its nodes: the load of the linear solve (each
    node pulled towards the fixed centre, less the mean pull) has an unsymmetric
    Jacobian once the nodes move, so no potential; the moving centre's pulls equal it at
    the reference state."""
    rng = np.random.default_rng(1)
    X, c, F = rng.standard_normal((4, 2)), np.zeros(2), 0.7

    def fixed_centre(u):
        r = X + u.reshape(4, 2) - c
        e = r / np.linalg.norm(r, axis=1)[:, None]
        return (F * (e - e.mean(axis=0))).ravel()   # dPhi/du if it had a potential
    u, h = 0.1 * rng.standard_normal(8), 1e-6
    J = np.array([(fixed_centre(u + h * v) - fixed_centre(u - h * v)) / (2 * h) for v in np.eye(8)]).T
    assert np.abs(J - J.T).max() > 1e-2 * np.abs(J).max()
    fol = FollowerForces(np.zeros((0, 4), np.int64), np.zeros((0, 2)), np.zeros(0),
                         radial_dofs=np.arange(8).reshape(4, 2), radial_vectors=X - c,
                         radial_group=np.zeros(4, np.int64), radial_force=[F])
    _, gr = fol.gradients(fol.state(np.zeros(8), 1.0))
    np.testing.assert_allclose(gr.ravel(), fixed_centre(np.zeros(8)), atol=1e-15)


def test_subdivision_carries_the_follower_forces_on_the_original_dofs():
    fr, x = random_frame()
    sub = subdivide(fr, [1, 3, 2, 1, 4, 2])
    assert sub.frame.follow is fr.follow
    # the frame's state with straight interior nodes has the same follower terms
    lam = 0.6
    y = np.concatenate([x, np.zeros(sub.frame.n_dof - fr.n_dof)])
    fa = fr.follow.scatter(fr.state(x, lam).follow, fr.n_dof, lam)
    fb = sub.frame.follow.scatter(sub.frame.state(y, lam).follow, sub.frame.n_dof, lam)
    np.testing.assert_array_equal(fb[:fr.n_dof], fa)
    assert not fb[fr.n_dof:].any()


def disc_with_active_loads(eps):
    """A small disc with pairs (one on a wall node), a cell, an inclusion pulling by
    force and one contracting by an imposed displacement, all of magnitude ``eps``."""
    p = network_to_problem(make_disc_network(12, R=1.0, seed=2, lam=0.2))
    wall = np.flatnonzero(p.fix[:, :2].any(axis=1))
    free = np.flatnonzero(~p.fix[:, :2].any(axis=1))
    q = add_pairs(p, [[free[3], free[40]], [wall[0], free[10]]], [eps, -0.5 * eps])
    q = add_cell(q, [0.1, 0.0], 0.2, 6, 10.0, eps)
    q = add_inclusion(q, [-0.3, 0.2], 0.15, force=eps)
    return add_inclusion(q, [0.3, -0.3], 0.12, contraction=eps)


def test_small_load_limit_of_active_loads_equals_the_linear_solve():
    """Pairs (one on a supported node), a cell, inclusions by force and by imposed
    contraction: at a tiny load the nonlinear solve is the linear one to 1e-8 in
    displacements (at the inclusion's supports the imposed ones), rotations, reactions
    (the pair's force at the wall node and the inclusion's forces included), the applied
    forces and the energy."""
    q = disc_with_active_loads(1e-11)
    lin = solve(q)
    sol, path = solve_problem_nonlinear(q, steps=1)
    for a, b in ((sol.displacement, lin.displacement), (sol.rotation, lin.rotation),
                 (sol.reaction, lin.reaction), (sol.applied_force, lin.applied_force)):
        assert np.abs(a - b).max() < 1e-8 * np.abs(b).max()
    assert abs(sol.energy / lin.energy - 1) < 1e-8
    # the linear differences are the nonlinear terms: they scale with the load
    big = disc_with_active_loads(1e-9)
    sol_b, _ = solve_problem_nonlinear(big, steps=1)
    lin_b = solve(big)
    ratio = np.abs(sol_b.displacement - lin_b.displacement).max() / np.abs(lin_b.displacement).max() / \
        (np.abs(sol.displacement - lin.displacement).max() / np.abs(lin.displacement).max())
    assert 50 < ratio < 200


PE = np.pi ** 2                       # Euler load pi^2 kappa / L^2 of the unit bar


def cantilever_pair_doc(F, n=4, mu=1e6):
    """A clamped bar of unit length (``n`` segments, kappa = 1) with a force pair between
    its clamped root and its free tip."""
    return {"femnet_problem": 1, "nodes": [[i / n, 0.0] for i in range(n + 1)],
            "fibres": [{"nodes": list(range(n + 1))}], "material": {"mu": mu, "kappa": 1.0},
            "supports": [{"node": 0, "fix": ["x", "y", "theta"]}],
            "pairs": [{"nodes": [0, n], "force": F}]}


def pinned_elastica_chord(ratio):
    """Chord / L of the inextensible pinned elastica at ``ratio`` P_E."""
    m = brentq(lambda m: (2 * ellipk(m) / np.pi) ** 2 - ratio, 1e-14, 1 - 1e-12)
    return 2 * ellipe(m) / ellipk(m) - 1


def test_pair_on_a_straight_bar_closed_forms():
    """A force pair from the clamped root to the free tip of a bar: below buckling the bar
    shortens by F L / mu exactly; the pair's force always points at the root, so the
    clamp feels no moment and the bar buckles at pi^2 kappa / L^2 (a dead tip load
    would buckle it at a quarter of that); beyond, the bar is the pinned elastica
    between root and tip (M = 0 at both ends), its chord the elastica's to 1e-3."""
    sol, _ = solve_problem_nonlinear(problem_from_dict(cantilever_pair_doc(0.5 * PE)), steps=2)
    np.testing.assert_allclose(sol.displacement[-1], [-0.5 * PE / 1e6, 0.0], rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(sol.reaction[0], 0.0, atol=1e-10)
    ratio = 1.5
    sol, path = solve_problem_nonlinear(problem_from_dict(cantilever_pair_doc(ratio * PE)), steps=10)
    note = next(n for n in sol.notes if "geometrically nonlinear" in n)
    lam_c = float(note.split("bifurcation at load factor ")[1].split()[0].rstrip(",:"))
    assert abs(lam_c * ratio - 1) < 2e-4, lam_c * ratio
    tip = np.array([1.0, 0.0]) + sol.displacement[-1]
    assert abs(np.linalg.norm(tip) / pinned_elastica_chord(ratio) - 1) < 1e-3
    assert abs(sol.reaction_moment[0]) < 1e-6 * ratio * PE and np.abs(sol.reaction[0]).max() < 1e-9
    # the applied force is the pair's, along the current chord
    np.testing.assert_allclose(sol.applied_force[-1], -ratio * PE * tip / np.linalg.norm(tip), rtol=1e-12)
    assert sol.status == "ok" and path["bow"].max() > 0.02


#: quasi-static minimisation (femnet active's path)
MINIMISE = NewtonOptions(on_indefinite="shift")


def buckled_disc(sign):
    """A bond pair of 30 kappa / l_c^2 on a small disc (L/l_c = 12), beyond the
    buckling of its bond (contractile) or of the segments it pushes (extensile)."""
    net = make_disc_network(12, R=1.0, seed=2, lam=0.2)
    p = network_to_problem(net)
    kappa = float(np.ravel(net.kappa)[0])
    return place_load(p, "bond", np.random.default_rng(1), force=sign * 30 * kappa * 12 ** 2, region=0.25)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_virial_identity_in_the_current_configuration(sign):
    """Far beyond the buckling of a bond: sum over the applied forces (the pair's, along
    its current line) and reactions of x (outer) F equals the sum over segments of the
    current chord (outer) end force, to 1e-9; and the global balances."""
    q, c = buckled_disc(sign)
    res = []
    solve_problem_path(q, [0.3, 1.0], lambda k, s: res.append(s), options=MINIMISE)
    s = res[-1]
    sol = s.solution
    lhs, rhs = am.virial(sol, s.end_forces)
    scale = np.sum(np.linalg.norm(s.chords, axis=1) * np.linalg.norm(s.end_forces[:, 3:5], axis=1))
    assert np.abs(lhs - rhs).max() < 1e-9 * scale
    with pytest.raises(ValueError, match="end_forces"):
        am.virial(sol)                          # a nonlinear state's g_s are its solve's
    F = sol.applied_force + sol.reaction
    assert np.abs(F.sum(axis=0)).max() < 1e-9 * np.abs(sol.applied_force).max()
    np.testing.assert_allclose(s.chords, am.chords(sol), atol=1e-12)
    # the state is far from the linear one: segments bowed, the transmission changed
    assert s.bow.max() > 0.01
    m = am.active_measures(sol, c, (0.15, 0.6), s.end_forces)
    lin = am.active_measures(solve(q), c, (0.15, 0.6))
    assert abs(m["A"] - lin["A"]) > 0.05


def test_virial_identity_of_a_periodic_box_beyond_buckling():
    """A periodic box (no supports) with a bond pair of 40 kappa / l_c^2 (its bond bowed,
    A of another sign than the linear one's): the image shifts enter the identity, and
    D (P less the members' virial) is the box's."""
    from femnet.network.periodic import make_periodic_network
    net = make_periodic_network(10, [2.2, 2.2], 1, lam=0.191, min_segment=1e-4)
    p = network_to_problem(net)
    kappa = float(np.ravel(net.kappa)[0])
    q, c = place_load(p, "bond", np.random.default_rng(2), force=40 * kappa * 10 ** 2)
    res = []
    solve_problem_path(q, [0.25, 1.0], lambda k, s: res.append(s), options=MINIMISE)
    s = res[-1]
    lhs, rhs = am.virial(s.solution, s.end_forces)
    scale = np.sum(np.linalg.norm(s.chords, axis=1) * np.linalg.norm(s.end_forces[:, 3:5], axis=1))
    assert np.abs(lhs - rhs).max() < 1e-9 * scale
    assert s.bow.max() > 0.02
    P = am.local_dipole(s.solution, c)
    D = am.boundary_dipole(s.solution, c, s.end_forces)
    np.testing.assert_allclose(D, P - rhs, atol=1e-12 * np.abs(P).max())


def test_cli_solves_a_problem_with_a_pair_nonlinearly(tmp_path):
    (tmp_path / "p.json").write_text(json.dumps(cantilever_pair_doc(0.5 * PE)))
    r = subprocess.run([sys.executable, "-m", "femnet", "solve", str(tmp_path / "p.json"), "--nonlinear",
                        "--steps", "2", "-o", str(tmp_path / "s.npz")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    d = np.load(tmp_path / "s.npz", allow_pickle=False)
    np.testing.assert_allclose(d["displacement"][-1, 0], -0.5 * PE / 1e6, rtol=1e-10)
    assert d["end_forces"].shape == (4, 6) and d["bow"].shape == (4,)
    np.testing.assert_allclose(d["applied_force"][-1], [-0.5 * PE, 0.0], rtol=1e-12)
