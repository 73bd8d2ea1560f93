"""``femnet solve PROBLEM.json --nonlinear``: problem files through the corotational frame."""

import json
import subprocess
import sys

import numpy as np
import pytest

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
