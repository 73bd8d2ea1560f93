"""The automatic solver choice (femnet.solvers.auto) and the tie crosslink's
rotation error (femnet.bulk.tensor.tie_rotation_tensor).

``auto`` must be CHOLMOD itself in 2D (bit-identical), take AMG-CG in 3D above
the crossover (more columns: later) or where the direct factor does not fit,
and then give the CHOLMOD answer to the certified residual, through the
bulk tensor and the frame solve alike.  The rotation
error of tied crosslinks is zero without end offsets and falls like D^2.
"""

import numpy as np
import pytest

import femnet.solvers.auto as auto
from femnet.bulk.moduli import moduli
from femnet.bulk.tensor import bulk_dofs, elastic_tensor, pin_one_per_cluster, tie_rotation_tensor
from femnet.errors import FemnetError
from femnet.frame.assembly import element_system
from femnet.frame.loads import LoadCase
from femnet.frame.response import compile_model, solve
from femnet.frame.nullspace import network_rigid_body_modes
from femnet.network import simple_cubic
from femnet.network.lattice3d import Welded
from femnet.network.periodic import make_periodic_network
from femnet.network.rods3d import make_rod_network
from femnet.solvers import DirectSolver, make_solver
from femnet.solvers.amg import AMGSolver


def test_choose_by_dimension_size_columns_and_memory():
    n1 = auto.crossover_dofs(1)
    assert auto.choose(10 * n1, 2, 1) == "cholmod"                  # 2D: always the factor
    assert auto.choose(0.5 * n1, 3, 1, available=1e12) == "cholmod"
    assert auto.choose(1.01 * n1, 3, 1, available=1e12) == "try-amg"
    assert auto.crossover_dofs(6) > n1                              # AMG pays per column
    assert auto.choose(1.01 * n1, 3, 6, available=1e12) == "cholmod"
    assert auto.choose(0.5 * n1, 3, 1, available=1e6) == "amg"     # the factor would not fit
    with pytest.raises(FemnetError, match="argument columns"):
        auto.choose(1000, 3, 0)


def test_auto_is_cholmod_in_2d_bit_identical():
    net = make_periodic_network(8.0, 2.5, 3, lam=0.1)
    a, b = elastic_tensor(net, ("cholmod", {})), elastic_tensor(net)     # default: auto
    assert np.array_equal(a.C, b.C)
    dofs, _ = bulk_dofs(net)
    assert isinstance(make_solver(element_system(net, dofs), ("auto", {"columns": 3})), DirectSolver)


def welded_lattice():
    return Welded(simple_cubic(5, l_b=0.05))


def test_auto_takes_amg_above_the_crossover_and_agrees(monkeypatch):
    net = welded_lattice()
    dofs, _ = bulk_dofs(net)
    K = element_system(net, dofs)
    opts = {"columns": 6, "B": lambda: network_rigid_body_modes(net, dofs), "available": 1e12}
    assert isinstance(make_solver(K, ("auto", opts)), DirectSolver)
    ref = elastic_tensor(net, ("cholmod", {}))
    monkeypatch.setattr(auto, "AMG_MIN_DOFS_3D", 100)
    s = make_solver(K, ("auto", opts))
    assert isinstance(s, auto.TryAMG)
    f = np.zeros(dofs.n_dof)
    f[dofs.trans[7, 1]] = 1.0
    x, info = s.solve(f)
    xd, _ = make_solver(K, ("cholmod", {})).solve(f)
    assert info.method == "amg" and np.max(info.residual) <= 1e-10
    e = x - xd
    assert np.sqrt(e @ (K @ e) / (f @ xd)) < 1e-8                  # energy-norm error
    got = elastic_tensor(net)                                       # the bulk path through auto
    assert np.max(np.abs(got.C - ref.C)) <= 1e-8 * np.max(np.abs(ref.C))


def test_try_amg_falls_back_to_cholmod_where_amg_does_not_certify(monkeypatch):
    net = welded_lattice()
    dofs, _ = bulk_dofs(net)
    K = element_system(net, dofs)
    monkeypatch.setattr(auto, "AMG_MIN_DOFS_3D", 100)
    monkeypatch.setattr(auto, "TRY_AMG_MAXITER", 2)
    s = make_solver(K, ("auto", {"B": network_rigid_body_modes(net, dofs), "available": 1e12}))
    f = np.zeros((dofs.n_dof, 2))
    f[dofs.trans[7, 1], 0] = f[dofs.trans[3, 2], 1] = 1.0
    x, info = s.solve(f)
    xd, _ = make_solver(K, ("cholmod", {})).solve(f)
    assert info.method == "cholmod" and np.array_equal(x, xd)


def test_auto_takes_amg_where_the_factor_does_not_fit():
    net = welded_lattice()
    dofs, _ = bulk_dofs(net)
    K = element_system(net, dofs)
    s = make_solver(K, ("auto", {"B": network_rigid_body_modes(net, dofs), "available": 1e6}))
    assert isinstance(s, AMGSolver)


def rods(capture, seed=1):
    """The networks the expectations below were measured on: the rod number
    before 2026-12-18 (``rod_count="uniform"``)."""
    l_c = 1.0 / 6.0
    return make_rod_network(6.0, 2.2, seed, l_b=l_c * (l_c / 0.1) ** 3, capture=capture * l_c,
                            min_segment=1e-4, rod_count="uniform")


def test_tie_rotation_error_zero_without_offsets_and_falls_like_D_squared():
    lattice = Welded(simple_cubic(3, l_b=0.05))
    assert np.all(tie_rotation_tensor(lattice, relax=True) == 0)
    ratio = []
    for D in (0.2, 0.1):
        net = rods(D)
        R = tie_rotation_tensor(net, relax=True)
        assert np.all(np.linalg.eigvalsh(R) > 0)
        ratio.append(np.trace(R) / 3 / (4 * moduli(elastic_tensor(net).C)["G"]))
    rate = np.log2(ratio[0] / ratio[1])
    assert 1.5 < rate < 2.5, (ratio, rate)              # measured 1.94 (docs/3d.md)
    with pytest.raises(FemnetError, match="net: "):
        tie_rotation_tensor(make_periodic_network(8.0, 2.5, 3, lam=0.1))


def test_frame_solve_passes_modes_and_columns_to_auto(monkeypatch):
    fm = compile_model(Welded(pin_one_per_cluster(simple_cubic(5, l_b=0.05))))
    f = np.zeros(fm.dofs.n_dof)
    f[fm.dofs.trans[7, 1]] = 1.0
    loads = [LoadCase("f", f, np.zeros((fm.geometry.n_nodes, 3)))]
    ref = solve(fm, loads, ("cholmod", {}))[0]
    monkeypatch.setattr(auto, "AMG_MIN_DOFS_3D", 100)
    got = solve(fm, loads, ("auto", {}))[0]
    assert got.info.method == "amg"
    e = got.x - ref.x
    assert np.sqrt(e @ (fm.system @ e) / (f @ ref.x)) < 1e-8


def test_rods_above_the_crossover_fall_back_to_the_factor(monkeypatch):
    net = rods(0.4, seed=2)                         # AMG-CG stalls near 1e-4 on random rods
    ref = elastic_tensor(net, ("cholmod", {}))
    monkeypatch.setattr(auto, "AMG_MIN_DOFS_3D", 100)
    given_up, stalls = [], auto.stalls

    def spy(tol, maxiter=None):
        give_up = stalls(tol, maxiter)

        def check(history):
            if give_up(history):
                given_up.append(len(history) - 1)
                return True
            return False
        return check
    monkeypatch.setattr(auto, "stalls", spy)
    got = elastic_tensor(net)                       # ball joints: no attempt, the factor at once
    assert got.status == ref.status == "regularized" and np.array_equal(got.C, ref.C)
    assert given_up == []
    got = elastic_tensor(net, ("auto", {"iterative": True}))       # an attempt, given up at once
    assert got.status == "regularized" and np.array_equal(got.C, ref.C)
    assert given_up == [auto.STALL_FROM]            # at the first check, not after 100 iterations


def test_predicted_iterations_from_the_recent_rate():
    tol = 1e-10
    h = 0.5 ** np.arange(21)                        # geometric: log(tol) / log(1/2) = 33.2 iterations
    assert auto.predicted_iterations(h, tol) == pytest.approx(np.log(tol) / np.log(0.5), rel=1e-12)
    fast_then_flat = np.concatenate([0.3 ** np.arange(11), 0.3 ** 10 * 0.99 ** np.arange(1, 11)])
    assert auto.predicted_iterations(fast_then_flat, tol) > 1000   # the early fall does not count
    assert auto.predicted_iterations(np.ones(5), tol) == np.inf
    give_up = auto.stalls(tol)
    assert not give_up(fast_then_flat[:auto.STALL_FROM])           # not checked before STALL_FROM
    assert give_up(fast_then_flat) and not give_up(h)
    with pytest.raises(FemnetError, match="history"):
        auto.predicted_iterations([1.0, 0.5], tol)
