"""``femnet solve PROBLEM.json --nonlinear``: problem files through the corotational frame."""

import json
import subprocess
import sys

import numpy as np
import pytest

from femnet.errors import FemnetError
from femnet.problem import Problem, solve
from femnet.nonlinear.problem import solve_problem_nonlinear

from test_nonlinear import elastica_tip


def cantilever_doc(n=20, P=3.0):
    return {"femnet_problem": 1,
            "nodes": [[i / n, 0.0] for i in range(n + 1)],
            "fibres": [{"nodes": list(range(n + 1))}],
            "material": {"mu": 1e5, "kappa": 1.0},
            "supports": [{"node": 0, "fix": ["x", "y", "theta"]}],
            "loads": [{"node": n, "force": [0.0, P]}]}


def test_cli_nonlinear_elastica(tmp_path):
    (tmp_path / "c.json").write_text(json.dumps(cantilever_doc()))
    r = subprocess.run([sys.executable, "-m", "femnet", "solve", str(tmp_path / "c.json"), "--nonlinear",
                        "--steps", "5", "-o", str(tmp_path / "sol.npz")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    d = np.load(tmp_path / "sol.npz", allow_pickle=False)
    for k in ("displacement", "rotation", "axial_force", "shear_force", "moment", "stretch_energy",
              "bend_energy", "reaction", "path_load", "path_energy", "path_iterations"):
        assert k in d.files
    ux, uy, th = elastica_tip(3.0)
    tip = d["displacement"][-1]
    assert abs(tip[0] - ux) < 1e-3 and abs(tip[1] - uy) < 1e-3 and abs(d["rotation"][-1, 1] - th) < 1e-3
    np.testing.assert_allclose(d["path_load"], np.arange(1, 6) / 5)
    np.testing.assert_allclose(d["reaction"][0], [0.0, -3.0], atol=1e-6)
    # support moment balances the load's moment about the clamp
    assert abs(d["reaction_moment"][0] + 3.0 * (1 + tip[0])) < 1e-5
    assert "geometrically nonlinear" in str(d["notes"])


@pytest.mark.parametrize("joint", ["hinged", "welded", "spring"])
def test_small_load_limit_equals_linear_problem_solve(joint):
    """Two crossing fibres, supports and a prescribed displacement: the nonlinear solve at
    a tiny load equals the linear problem engine (all crosslink kinds)."""
    pts = np.array([[0, 0], [0.5, 0.5], [1, 1], [0, 1], [1, 0], [0.25, 0.25], [0.75, 0.25]], float)
    prob = Problem.from_fibres(pts, [[0, 5, 1, 2], [3, 1, 6, 4]], mu=1.0, kappa=0.01, joint=joint,
                               k_theta=0.05)
    fix = np.zeros((7, 3), bool)
    fix[[0, 2, 3], :2] = True
    fix[4, :2] = True
    eps = 1e-11
    pres = np.zeros((7, 2))
    pres[4] = [eps, -2 * eps]
    force = np.zeros((7, 2))
    force[1] = [eps, 0.3 * eps]
    force[5] = [0.0, -eps]
    prob = prob.with_loads(force=force, prescribed=pres, fix=fix)
    lin = solve(prob)
    sol, path = solve_problem_nonlinear(prob, steps=1)
    scale = np.abs(lin.displacement).max()
    assert np.abs(sol.displacement - lin.displacement).max() < 1e-8 * scale
    assert np.abs(sol.rotation - lin.rotation).max() < 1e-8 * np.abs(lin.rotation).max()
    assert np.abs(sol.reaction - lin.reaction).max() < 1e-8 * np.abs(lin.reaction).max()
    np.testing.assert_allclose(sol.energy, lin.energy, rtol=1e-8)
    assert path["path_iterations"][0] >= 1


def test_nonlinear_needs_a_problem_file(tmp_path):
    from femnet.cli import main
    assert main(["solve", str(tmp_path / "net.npz"), "--nonlinear"]) == 2


def test_periodic_strain_problem_small_strain_limit():
    """A periodic Mikado box under a tiny imposed simple shear (total displacements,
    image shifts E (s box), no supports): nonlinear = linear problem engine."""
    from femnet.network.periodic import make_periodic_network
    from femnet.problem.convert import network_to_problem
    net = make_periodic_network(10, [2.2, 2.2], 1, lam=0.191, min_segment=1e-4)
    prob = network_to_problem(net)
    prob.strain = np.array([[0.0, 1e-10], [0.0, 0.0]])
    lin = solve(prob)
    sol, path = solve_problem_nonlinear(prob, steps=1)
    assert abs(sol.energy / lin.energy - 1) < 1e-8
    assert np.abs(sol.displacement - lin.displacement).max() < 1e-8 * np.abs(lin.displacement).max()


# -- von Mises truss: snap-through, closed form -----------------------------------------
#: half-span, rise, stretching modulus of the shallow two-bar truss
VM_A, VM_H, VM_MU = 1.0, 0.1, 1.0
VM_L0 = np.hypot(VM_A, VM_H)


def vm_load(w):
    """Exact load P(w) of the two-bar truss at apex deflection ``w`` (downward):
    ``P = 2 mu (L0 - l) / L0 (h - w) / l``, ``l = sqrt(a^2 + (h - w)^2)``."""
    l = np.hypot(VM_A, VM_H - w)
    return 2 * VM_MU * (VM_L0 - l) / VM_L0 * (VM_H - w) / l


def vm_limit():
    """``(w, P)`` at the upper limit point, dP/dw = 0."""
    from scipy.optimize import minimize_scalar
    r = minimize_scalar(lambda w: -vm_load(w), bounds=(0, VM_H), method="bounded",
                        options=dict(xatol=1e-12))
    return r.x, -r.fun


def vm_doc(P, n=4):
    """The truss as a problem file: two fibres of ``n`` segments (bars with kappa =
    0.01, far from their Euler load, so they stay straight: an exact pin-jointed
    truss), hinged at the apex, pinned at the supports, apex load ``P`` downward."""
    t = np.linspace(0, 1, n + 1)[:-1]
    pts = np.vstack([np.column_stack([-VM_A + VM_A * t, VM_H * t]),
                     np.column_stack([VM_A - VM_A * t, VM_H * t]), [[0.0, VM_H]]])
    apex = 2 * n
    return {"femnet_problem": 1, "nodes": pts.tolist(),
            "fibres": [{"nodes": list(range(n)) + [apex]}, {"nodes": list(range(n, 2 * n)) + [apex]}],
            "material": {"mu": VM_MU, "kappa": 0.01}, "crosslinks": {"kind": "hinged"},
            "supports": [{"node": 0, "fix": ["x", "y"]}, {"node": n, "fix": ["x", "y"]}],
            "loads": [{"node": apex, "force": [0.0, -P]}]}, apex


def vm_frame(P):
    from femnet.nonlinear.corotational import Frame
    from femnet.io.problemfile import problem_from_dict
    from femnet.problem.linear import imposed_end_displacements, prepare
    doc, apex = vm_doc(P)
    prob = problem_from_dict(doc)
    model, load, _, _ = prepare(prob)
    fr = Frame.from_model(model, d0=imposed_end_displacements(prob), f=load.nodal)
    return fr, model.dofs.trans[apex, 1]


def test_load_control_stops_at_the_von_mises_limit_point():
    from femnet.errors import FloppyNetworkError
    from femnet.nonlinear.path import solve_path
    _, P_lim = vm_limit()
    P0 = 1.5 * P_lim
    fr, _ = vm_frame(P0)
    with pytest.raises(FloppyNetworkError) as info:
        solve_path(fr, np.arange(1, 11) / 10)
    lo, hi = info.value.load_factor * P0, info.value.load_factor_failed * P0
    assert lo <= P_lim * (1 + 1e-9) and hi >= P_lim * (1 - 1e-3) and hi - lo < 1e-3 * P_lim


def test_arc_length_traces_the_von_mises_snap_through_exactly():
    from femnet.nonlinear.newton import NewtonOptions
    from femnet.nonlinear.path import solve_path
    w_lim, P_lim = vm_limit()
    P0 = 1.5 * P_lim
    fr, wdof = vm_frame(P0)
    pts = []
    res = solve_path(fr, np.arange(1, 11) / 10, NewtonOptions(arc_length=True),
                     callback=lambda k, x, lam, st, t: pts.append((-x[wdof], lam * P0)))
    w, P = np.array(pts).T
    # every converged point lies on the closed-form curve, through the limit point
    # and down the unstable branch (P falls to the lower limit point -P_lim and rises)
    assert np.abs(P - vm_load(w)).max() < 1e-8 * P_lim
    up = P[w < VM_H]                            # before the truss is flat
    assert np.max(up) <= P_lim * (1 + 1e-9) and np.max(up) > 0.9 * P_lim
    assert np.min(P) < -0.9 * P_lim and np.all(np.diff(w) > 0)
    assert np.any(np.diff(res.path["path_load"]) < 0) and res.path["path_shifted"].sum() > 0
    # it ends at load factor 1 on the inverted branch: w > 2 h, P(w) = P0
    assert res.path["path_load"][-1] == 1.0 and w[-1] > 2 * VM_H
    # stored energy = that of the two straight bars
    l = np.hypot(VM_A, VM_H - w)
    np.testing.assert_allclose(res.path["path_energy"], VM_MU * (l - VM_L0) ** 2 / VM_L0,
                               rtol=1e-8, atol=1e-14)
    assert "arc-length" in res.summary()


def test_cli_arc_length_snap_through(tmp_path):
    _, P_lim = vm_limit()
    doc, apex = vm_doc(1.5 * P_lim)
    (tmp_path / "vm.json").write_text(json.dumps(doc))
    args = [sys.executable, "-m", "femnet", "solve", str(tmp_path / "vm.json"), "--nonlinear"]
    r = subprocess.run(args + ["-o", str(tmp_path / "lc.npz")], capture_output=True, text=True)
    assert r.returncode == 2 and "limit point" in r.stderr and "arc-length continuation" in r.stderr
    r = subprocess.run(args + ["--arc-length", "-o", str(tmp_path / "al.npz")], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    d = np.load(tmp_path / "al.npz", allow_pickle=False)
    for k in ("displacement", "rotation", "axial_force", "reaction", "path_load", "path_energy",
              "path_iterations"):
        assert k in d.files
    assert d["path_load"][-1] == 1.0 and np.any(np.diff(d["path_load"]) < 0)
    w = -d["displacement"][apex, 1]
    assert abs(vm_load(w) - 1.5 * P_lim) < 1e-8 * P_lim and w > 2 * VM_H
    np.testing.assert_allclose(d["reaction"][[0, 4]].sum(axis=0), [0.0, 1.5 * P_lim], atol=1e-10)
    assert "arc-length" in str(d["notes"])


def test_arc_length_needs_nonlinear(tmp_path, capsys):
    from femnet.cli import main
    assert main(["solve", str(tmp_path / "p.json"), "--arc-length"]) == 2
    assert "--arc-length needs --nonlinear" in capsys.readouterr().err
