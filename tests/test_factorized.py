"""The one factorized solve (femnet.frame.factorized): energies taken from the
certifying residual products against a pass of their own, the solver's
product contract on both refinement paths, the backward half-solve, the
column-wise energy balance, and the solver policy."""

import numpy as np
import pytest

from femnet.errors import IllConditionedError
from femnet.frame.factorized import energy_balance, factorize, solver_spec
from femnet.frame.loads import dipole_columns
from femnet.frame.response import compile_model, solve
from femnet.greens.sources import crosslinks_on_two_filaments, force_columns
from femnet.network import make_disc_network
from femnet.network.periodic import make_periodic_network
from femnet.problem.convert import network_to_problem
from femnet.problem.linear import prepare


@pytest.fixture(scope="module")
def periodic():
    return make_periodic_network(15.0, 2.5, 7, lam=0.191, min_segment=1e-3)


def source_rhs(net, model, k=4):
    nodes, fils = crosslinks_on_two_filaments(net)
    nodes, fils = nodes[:k], fils[:k, 0]
    Bf = force_columns(net, model.dofs, nodes, fils)
    Bd, elems, cols, d0 = dipole_columns(net, model.dofs, nodes, fils, 1.0, model.system)
    return np.column_stack([Bf, Bd]), (elems, cols + 2 * k, d0)


def test_energies_from_the_residual_products_equal_their_own_pass(periodic):
    model = compile_model(periodic, hold_clusters=True)
    fz = factorize(model, ("cholmod", {}))
    B, imposed = source_rhs(periodic, model)
    X, info, e = fz.solve_energies(B, imposed)
    ref = fz.energies(X, imposed)
    assert info.refinements >= 1                     # some columns certified on the second pass
    for kind in ("stretch", "bend", "twist", "spring", "total"):     # (imposed ends: rounding of
        np.testing.assert_allclose(e[kind], ref[kind], rtol=1e-12,   # P x + d0, which nearly cancel)
                                   atol=1e-12 * np.abs(ref[kind]).max(initial=0.0))
    fz.check_energy(B, X, e["total"], imposed)


@pytest.mark.parametrize("backend", ["cholmod", "superlu"])
def test_the_last_residual_product_of_a_column_is_of_its_returned_value(periodic, backend):
    """Both refinement paths (forward certificate; correction solve) honour
    DirectSolver.solve's ``product`` contract."""
    model = compile_model(periodic, hold_clusters=True)
    fz = factorize(model, (backend, {}))
    B, _ = source_rhs(periodic, model)
    last = {}

    def product(Xt, cols):
        for j, c in enumerate(cols):
            last[int(c)] = Xt[:, j].copy()
        return model.system @ Xt
    X, _ = fz.solve_columns(B, product=product)
    assert sorted(last) == list(range(B.shape[1]))
    for c, x in last.items():
        assert np.array_equal(x, X[:, c])


def test_midpoints_and_springs_energies():
    net = make_disc_network(12.0, R=0.8, seed=3, lam=0.191)
    model = compile_model(net, midpoints=True)
    fz = factorize(model)
    B = np.column_stack([np.random.default_rng(1).standard_normal(model.dofs.n_dof)])
    X, _, e = fz.solve_energies(B)
    ref = fz.energies(X)
    np.testing.assert_allclose(e["total"], ref["total"], rtol=1e-12)
    prob = network_to_problem(net, force=(0.3, -0.2), joint="spring", k_theta=0.05)
    pmodel, load, _, _ = prepare(prob)
    pz = factorize(pmodel)
    idx, d0 = load.imposed
    imposed = (idx, np.zeros(len(idx), np.int64), d0)
    X, _, e = pz.solve_energies(load.rhs[:, None], imposed)
    ref = pz.energies(X, imposed)
    assert e["spring"].sum() > 0
    for kind in ("stretch", "bend", "spring", "total"):
        np.testing.assert_allclose(e[kind], ref[kind], rtol=1e-12, atol=1e-300)
    (sol,) = solve(pmodel, [load])
    np.testing.assert_allclose(sol.energy, e["total"][0], rtol=1e-12)


def test_backward_of_forward_is_the_solve(periodic):
    model = compile_model(periodic, hold_clusters=True)
    F = factorize(model).factor.cholmod_factor
    if F is None:
        pytest.skip("femnet's CHOLMOD binding is not available")
    B = np.asfortranarray(np.random.default_rng(2).standard_normal((model.dofs.n_dof, 3)))
    np.testing.assert_allclose(F.backward(F.forward(B)), F.solve(B), rtol=0, atol=1e-12 * np.abs(F.solve(B)).max())


def test_energy_balance_refuses_a_perturbed_solution(periodic):
    model = compile_model(periodic, hold_clusters=True)
    fz = factorize(model)
    B, imposed = source_rhs(periodic, model, k=2)
    X, _, e = fz.solve_energies(B, imposed)
    work, scale = energy_balance(fz.system, B, X, imposed)
    np.testing.assert_allclose(e["total"], work, rtol=1e-9)
    with pytest.raises(IllConditionedError, match="energy balance violated for column 3"):
        fz.check_energy(B, X, e["total"] * np.array([1, 1, 1, 1 + 1e-6, 1, 1]), imposed)


def test_solver_policy_sets_the_near_null_space_once(periodic):
    model = compile_model(periodic, hold_clusters=True)
    name, opts = solver_spec(model, "amg")
    assert name == "amg" and opts["B"].shape == (model.dofs.n_dof, 3)
    name, opts = solver_spec(model, ("auto", {"tol": 1e-9}), columns=6)
    assert opts["columns"] == 6 and opts["tol"] == 1e-9 and opts["iterative"] is False
    assert callable(opts["B"]) and opts["B"]().shape == (model.dofs.n_dof, 3)
    assert solver_spec(model, ("amg", {"B": None}))[1]["B"] is None       # the caller's own
    assert solver_spec(model, "cholmod") == ("cholmod", {})


def test_the_field_table_is_every_array_of_a_solution(tmp_path):
    """A solution with members holds exactly the stored fields of its dimension
    (frame.solution.FIELDS); the solution file writes them all; a field of the
    other dimension reads None and an unknown one is refused."""
    from femnet.frame.solution import STORED, Solution, fields_of
    from femnet.io.npz import load_solution, save_solution
    from femnet.problem.fibres3d import problem_from_fibres3d
    from femnet.problem.linear import solve as solve_problem
    net = make_disc_network(12.0, R=0.8, seed=3, lam=0.191)
    (sol2,) = solve(net, [("dipole", {})], members=True)
    rng = np.random.default_rng(7)                      # the fibres of tests/data/golden/fibres3d.csv
    a = rng.uniform(0, 1.5, (150, 3))
    d = rng.normal(size=(150, 3))
    lines = [np.array([p, p + q / np.linalg.norm(q)]) for p, q in zip(a, d)]
    prob = problem_from_fibres3d(lines, 0.08, joint="welded")
    fix = prob.fix.copy()
    fix[0] = True
    fix[[5, 9], :3] = True
    force = np.zeros((prob.n_nodes, 3))
    force[12] = (0.001, -0.002, 0.0005)
    sol3 = solve_problem(prob.with_loads(fix=fix, force=force))
    for sol, dim in ((sol2, 2), (sol3, 3)):
        assert set(sol.results) == {f.name for f in fields_of(dim) if f.stored}
        other = {f.name for f in fields_of(5 - dim)} - {f.name for f in fields_of(dim)}
        assert other and all(getattr(sol, k) is None for k in other)
        save_solution(tmp_path / f"s{dim}.npz", sol)
        _, arrays = load_solution(tmp_path / f"s{dim}.npz")
        assert {f.name for f in fields_of(dim)} <= set(arrays)
    assert set(STORED) > set(sol2.results) and "applied_force" not in STORED
    with pytest.raises(TypeError, match="no field 'torsion'"):
        Solution(sol2.model, sol2.load, sol2.x, sol2.info, sol2.displacement, torsion=1.0)
