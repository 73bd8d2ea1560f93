"""The 3D corotational element (femnet.nonlinear.corotational3d) against exact results:
finite differences, rigid motions, the linear 3D solve, the 2D nonlinear solve of a
planar problem, closed forms of a twisted bar."""

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from femnet.io.problemfile import problem_from_dict
from femnet.frame.elements import element_factors, factors_to_blocks
from femnet.nonlinear.corotational import Frame
from femnet.nonlinear.corotational3d import (Frame3D, quaternion, quaternion_product, rotation_matrix,
                                             rotation_vector, tangent_correction, tangent_operator,
                                             tangent_operator_inverse)
from femnet.nonlinear.path import solve_path
from femnet.nonlinear.problem import solve_problem_nonlinear
from femnet.problem import Problem, solve

sys.path.insert(0, str(Path(__file__).parent))
from independent_rod3d import rod_tip  # noqa: E402
from test_nonlinear import assert_gradient_and_jacobian, elastica_tip  # noqa: E402
from test_nonlinear_benchmarks import PE, elastica_shortening  # noqa: E402
from test_problem3d import embed, frame3d  # noqa: E402


def spin(W):
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


def test_rotation_vector_maps_against_finite_differences():
    rng = np.random.default_rng(1)
    h = 1e-6
    for psi in [*rng.standard_normal((3, 3)), np.array([1e-3, -2e-3, 5e-4]), np.array([2.0, 1.5, -1.0])]:
        R, T = rotation_matrix(psi[None])[0], tangent_operator(psi[None])[0]
        g = rng.standard_normal(3)
        for j in range(3):
            e = h * np.eye(3)[j]
            dR = (rotation_matrix((psi + e)[None])[0] - rotation_matrix((psi - e)[None])[0]) / (2 * h)
            assert np.abs(spin(dR @ R.T) - T[:, j]).max() < 1e-8
        # the rotation-vector correction of the tangent: sym d(T^T g)/d psi
        J = np.column_stack([(tangent_operator((psi + e)[None])[0].T @ g
                              - tangent_operator((psi - e)[None])[0].T @ g) / (2 * h) for e in h * np.eye(3)])
        assert np.abs(tangent_correction(psi[None], g[None])[0] - 0.5 * (J + J.T)).max() < 1e-8
        assert np.abs(tangent_operator_inverse(psi[None])[0] @ T - np.eye(3)).max() < 1e-13
        # quaternions: the product is the composition, the logarithm the inverse of exp
        q = quaternion_product(quaternion(psi[None]), quaternion(-0.3 * psi[None]))
        assert np.abs(rotation_vector(q)[0] - 0.7 * psi).max() < 1e-13 * max(1.0, np.abs(psi).max())
    R2 = rotation_matrix(np.array([[0.4, -0.2, 0.9]]))[0] @ rotation_matrix(np.array([[-1.0, 0.5, 0.3]]))[0]
    q2 = quaternion_product(quaternion(np.array([[0.4, -0.2, 0.9]])), quaternion(np.array([[-1.0, 0.5, 0.3]])))
    assert np.abs(rotation_matrix(rotation_vector(q2))[0] - R2).max() < 1e-14


def random_frame(seed, e=5, springs=True):
    rng = np.random.default_rng(seed)
    sd = [[3, 4, 5, 9, 10, 11], [15, 16, 17, -1, -1, -1]] if springs else None
    return Frame3D(rng.standard_normal((e, 3)), np.arange(12 * e).reshape(e, 12), rng.uniform(0.5, 2, e),
                   rng.uniform(0.01, 0.1, e), 12 * e, kappa_t=rng.uniform(0.01, 0.1, e),
                   spring_dofs=sd, spring_k=[0.3, 0.7] if springs else None), rng


@pytest.mark.parametrize("scale", [1e-3, 0.3, 1.0, 2.5])
def test_element_force_is_energy_gradient_and_tangent_its_jacobian(scale):
    fr, rng = random_frame(3)
    assert_gradient_and_jacobian(fr, scale * rng.standard_normal(fr.n_dof), 1e-6 * max(scale, 1e-2), 1e-7)


def test_tangent_at_rest_is_the_linear_3d_element():
    fr, _ = random_frame(4, springs=False)
    Kt = fr.tangent(fr.state(np.zeros(fr.n_dof), 0.0))
    F, k, _, _ = element_factors(fr.vectors, fr.kappa, fr.mu, fr.kappa_t)
    K = factors_to_blocks(F, k)
    assert np.abs(Kt.Ke - K).max() < 1e-12 * np.abs(K).max()


@pytest.mark.parametrize("axis,angle", [((0.3, -0.8, 0.5), 1.1), ((0, 0, 1), 2.9), ((1, 1, 0), -2.0)])
def test_finite_rigid_rotation_costs_nothing_and_rotates_the_forces(axis, angle):
    fr, rng = random_frame(5)
    x = 0.3 * rng.standard_normal(fr.n_dof)
    E0, st0 = fr.energy(x, 0.0)
    om = angle * np.asarray(axis, float) / np.linalg.norm(axis)
    Q = rotation_matrix(om[None])[0]
    d = fr.gather(x)
    qo = np.repeat(quaternion(om[None]), len(d), axis=0)
    turn = lambda psi: rotation_vector(quaternion_product(qo, quaternion(psi)))  # noqa: E731
    y = np.concatenate([d[:, 0:3] @ Q.T, turn(d[:, 3:6]), (fr.vectors + d[:, 6:9]) @ Q.T - fr.vectors,
                        turn(d[:, 9:12])], axis=1).ravel()
    E1, st1 = fr.energy(y, 0.0)
    # (the second spring holds a rotation against a fixed one: a rigid rotation strains it)
    s0, s1 = fr.energies(st0)[2], fr.energies(st1)[2]
    assert abs((E1 - s1[3:].sum()) - (E0 - s0[3:].sum())) < 1e-12 * E0
    f0, f1 = fr.element_forces(st0), fr.element_forces(st1)
    assert np.abs(f1[:, 6:9] - f0[:, 6:9] @ Q.T).max() < 1e-11 * np.abs(f0).max()
    m0, m1 = fr.end_moments(st0), fr.end_moments(st1)
    assert np.abs(m1 - m0 @ Q.T).max() < 1e-11 * np.abs(m0).max()


def test_twisted_straight_bar_stores_the_closed_form_at_any_angle():
    # one element along a skew axis, end b turned about the axis by phi (beyond pi/2)
    t = np.array([0.2, -0.5, 0.7])
    fr = Frame3D(t[None], np.arange(12)[None], 3.0, 0.2, 12, kappa_t=0.15)
    l = np.linalg.norm(t)
    for phi in (1e-7, 0.4, 2.5):
        x = np.zeros(12)
        x[9:12] = phi * t / l
        E, st = fr.energy(x, 0.0)
        assert abs(E - 0.15 * phi ** 2 / (2 * l)) < 1e-12 * max(E, 1e-300)
        assert abs(st.phi[0] - phi) < 1e-14 and np.abs(st.A["b"]).max() < 1e-15


def test_rewrap_keeps_the_rotation_and_shortens_the_vector():
    fr, rng = random_frame(6, springs=False)
    x = 0.2 * rng.standard_normal(fr.n_dof)
    x[3:6] = 4.2 * np.array([0.6, 0.0, 0.8])                 # beyond 1.25 pi
    E0, st0 = fr.energy(x, 0.0)
    y, z = fr.rewrap(x, x.copy())
    assert np.linalg.norm(y[3:6]) == pytest.approx(2 * np.pi - 4.2)
    assert np.array_equal(y, z)
    assert abs(fr.energy(y, 0.0)[0] - E0) < 1e-12 * E0
    assert fr.rewrap(y)[0] is y


@pytest.mark.parametrize("kind", ["welded", "spring"])
def test_small_load_is_the_linear_3d_solve(kind):
    prob = frame3d(kind)
    if kind == "spring":
        prob.k_theta[:] = 0.05
    lin = solve(prob)
    errs = []
    for eps in (1e-10, 1e-12):
        small = replace(prob, force=eps * prob.force, moment_value=eps * prob.moment_value)
        sol, _ = solve_problem_nonlinear(small, steps=1)
        err = max(np.abs(getattr(sol, k) / eps - getattr(lin, k)).max() / np.abs(getattr(lin, k)).max()
                  for k in ("displacement", "rotation", "axial_force", "torque", "end_force", "end_moment",
                            "reaction", "reaction_moment"))
        errs.append(max(err, abs(sol.energy / eps ** 2 - lin.energy) / lin.energy))
    assert errs[1] < 1e-10
    assert 30 < errs[0] / errs[1] < 300           # the nonlinear correction, linear in the load


def planar_problems():
    cant = Problem.read("tests/data/reference/cantilever.json")
    yield "cantilever", replace(cant, force=20 * cant.force, moment_value=20 * cant.moment_value,
                                prescribed=20 * cant.prescribed)
    from femnet.network import make_disc_network
    from femnet.problem.convert import network_to_problem
    yield "network", network_to_problem(make_disc_network(10.0, R=0.9, seed=4, lam=0.3), force=[0.2, -0.5])


@pytest.mark.parametrize("name,prob", list(planar_problems()), ids=lambda v: v if isinstance(v, str) else "")
def test_planar_problem_in_3d_is_the_2d_nonlinear_solve(name, prob):
    s2, p2 = solve_problem_nonlinear(prob, steps=4, segment_elements=2)
    s3, p3 = solve_problem_nonlinear(embed(prob), steps=4, segment_elements=2)
    u, th = np.abs(s2.displacement).max(), np.abs(s2.rotation).max()
    assert u > 0.05                                          # a large deformation
    tol = 1e-8
    assert np.abs(s3.displacement[:, :2] - s2.displacement).max() <= tol * u
    assert np.abs(s3.rotation[..., 2] - s2.rotation).max() <= tol * th
    assert np.abs(s3.rotation[..., :2]).max() <= tol * th
    assert np.abs(s3.axial_force - s2.axial_force).max() <= tol * np.abs(s2.axial_force).max()
    assert np.abs(s3.end_moment[..., 2] - s2.moment).max() <= tol * np.abs(s2.moment).max()
    assert abs(s3.energy - s2.energy) <= tol * s2.energy
    assert np.abs(s3.reaction[:, :2] - s2.reaction).max() <= tol * np.abs(s2.reaction).max()
    assert np.array_equal(p2["path_load"], p3["path_load"])


def test_cantilever_along_any_axis_is_the_planar_one():
    # the 2D elastica cantilever (clamped, dead tip load) along x in the plane, and the
    # same beam along a skew axis in 3D loaded across it
    n, a = 8, 3.0
    v2 = np.tile([1.0 / n, 0.0], (n, 1))
    nd2 = np.full((n + 1, 3), -1)
    nd2[1:] = np.arange(3 * n).reshape(n, 3)
    f2 = np.zeros(3 * n)
    f2[nd2[-1, 1]] = a
    r2 = solve_path(Frame(v2, np.column_stack([nd2[:-1], nd2[1:]]), 1e6, 1.0, 3 * n, f=f2), np.arange(1, 6) / 5)
    t = np.array([0.3, 0.9, -0.3])
    t /= np.linalg.norm(t)
    q = np.cross(t, [1.0, 0.0, 0.0])
    q /= np.linalg.norm(q)
    nd3 = np.full((n + 1, 6), -1)
    nd3[1:] = np.arange(6 * n).reshape(n, 6)
    f3 = np.zeros(6 * n)
    f3[nd3[-1, :3]] = a * q
    fr3 = Frame3D(np.tile(t / n, (n, 1)), np.column_stack([nd3[:-1], nd3[1:]]), 1e6, 1.0, 6 * n, f=f3)
    r3 = solve_path(fr3, np.arange(1, 6) / 5)
    u2, u3 = r2.x[nd2[-1, :2]], r3.x[nd3[-1, :3]]
    assert np.abs(u3 - (u2[0] * t + u2[1] * q)).max() < 1e-10
    assert np.abs(r3.x[nd3[-1, 3:]] - r2.x[nd2[-1, 2]] * np.cross(t, q)).max() < 1e-10


def rod_doc(t, force, moment=None, kappa_t=2 / 3):
    """One segment clamped at the origin along the unit vector ``t`` (L = kappa = 1), a dead
    tip force and (optionally) a tip moment."""
    loads = [{"node": 1, "force": list(force)}]
    if moment is not None:
        loads.append({"node": 1, "fibre": 0, "moment": list(moment)})
    return {"femnet_problem": 1, "dim": 3, "nodes": [[0, 0, 0], list(t)], "fibres": [{"nodes": [0, 1]}],
            "material": {"mu": 1e6, "kappa": 1.0, "kappa_t": kappa_t},
            "supports": [{"node": 0, "fix": ["x", "y", "z", "theta"]}], "loads": loads}


def test_cli_out_of_plane_cantilever_is_the_planar_elastica(tmp_path):
    """``femnet solve p.json --nonlinear`` of a 3D cantilever along x loaded along z: the
    elastica of the x-z plane (within 1e-3 with auto), the 3D solution keys."""
    P = 3.0
    (tmp_path / "c.json").write_text(json.dumps(rod_doc([1.0, 0, 0], [0.0, 0.0, P])))
    r = subprocess.run([sys.executable, "-m", "femnet", "solve", str(tmp_path / "c.json"), "--nonlinear",
                        "--steps", "5", "-o", str(tmp_path / "sol.npz")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    d = np.load(tmp_path / "sol.npz", allow_pickle=False)
    shapes = dict(displacement=(2, 3), rotation=(1, 2, 3), axial_force=(1,), torque=(1,),
                  end_force=(1, 2, 3), end_moment=(1, 2, 3), reaction=(2, 3), reaction_moment=(2, 3),
                  twist_energy=(1,), path_load=(5,), segment_elements=(1,))
    assert {k: d[k].shape for k in shapes} == shapes
    ux, uz, th = elastica_tip(P)
    tip = d["displacement"][1]
    assert np.abs(tip - [ux, 0.0, uz]).max() < 1e-3 * abs(uz)
    # turned by th about -y (x toward z), nothing else
    assert np.abs(d["rotation"][0, 1] - [0.0, -th, 0.0]).max() < 1e-3 * th
    np.testing.assert_allclose(d["reaction"][0], [0.0, 0.0, -P], atol=1e-6 * P)
    # the clamp's moment balances the load's about it: -(r_tip x F)
    assert np.abs(d["reaction_moment"][0] + np.cross([1 + tip[0], 0.0, tip[2]], [0.0, 0.0, P])).max() < 1e-6
    assert str(d["status"]) == "ok" and d["path_error"][-1] <= 2.5e-4


def test_skew_tip_force_and_torque_against_the_kirchhoff_rod():
    """A cantilever along a skew axis under a skew tip force and a tip moment (bending and
    twisting it by about a radian) against the Kirchhoff rod by shooting
    (tests/independent_rod3d.py): fixed counts converge as h^4, ``auto`` within its
    tolerance; the clamp's reactions are the rod's."""
    t = np.array([0.3, 0.9, -0.3]) / np.linalg.norm([0.3, 0.9, -0.3])
    F, M = np.array([1.5, -2.0, 1.0]), np.array([0.4, 0.8, -0.6])
    u, psi, m0 = rod_tip(t, F, M)
    prob = problem_from_dict(rod_doc(t, F, M))
    err = []
    for seg in (2, 4, "auto"):
        sol, path = solve_problem_nonlinear(prob, segment_elements=seg)
        err.append(max(np.abs(sol.displacement[1] - u).max() / np.abs(u).max(),
                       np.abs(sol.rotation[0, 1] - psi).max() / np.abs(psi).max()))
    assert 12 < err[0] / err[1] < 20                  # h^4: 2.9e-3, 1.7e-4
    assert err[2] < 5e-4 and path["path_error"][-1] <= 2.5e-4
    np.testing.assert_allclose(sol.reaction[0], -F, atol=1e-9)
    assert np.abs(sol.reaction_moment[0] + m0).max() < 1e-3 * np.abs(m0).max()


@pytest.mark.parametrize("arc_length", [False, True])
def test_column_free_to_buckle_in_any_direction_gives_the_planar_shortening(arc_length):
    """A straight pinned column (ball joints, neither transverse direction held) under 1.5
    P_E: the bifurcation is double (any bending plane), the solve finds it, takes a stable
    branch and ends on the planar elastica's shortening within 1e-3, deflected across its
    axis only."""
    doc = {"femnet_problem": 1, "dim": 3, "nodes": [[0, 0, 0], [1, 0, 0]], "fibres": [{"nodes": [0, 1]}],
           "material": {"mu": 1e6, "kappa": 1.0},
           "supports": [{"node": 0, "fix": ["x", "y", "z"]}, {"node": 1, "fix": ["y", "z"]}],
           "loads": [{"node": 1, "force": [-1.5 * PE, 0.0, 0.0]}]}
    sol, path = solve_problem_nonlinear(problem_from_dict(doc), arc_length=arc_length)
    assert abs(-sol.displacement[1, 0] / elastica_shortening(1.5) - 1) < 1e-3
    assert "bifurcat" in str(sol.notes) and sol.status == "ok" and np.all(path["path_negative"] == 0)
    # the bent column: end rotations (of the elastica at 1.5 P_E, about 1.2 rad) about an
    # axis across x
    assert np.abs(sol.rotation[0, :, 0]).max() < 1e-8 and np.abs(sol.rotation[0]).max() > 1.0
