"""No iterative solve runs unbounded (femnet.solvers.amg): a default
iteration cap from the size, a stop where the recent rate cannot reach the
target, and one line saying so."""

import numpy as np
import pytest

from femnet.bulk.strain import imposed_displacements, strain_rhs, unit_strains
from femnet.bulk.tensor import bulk_dofs
from femnet.errors import IllConditionedError
from femnet.frame.assembly import element_system
from femnet.frame.nullspace import network_rigid_body_modes
from femnet.network import simple_cubic
from femnet.network.lattice3d import Welded
from femnet.network.rods3d import make_rod_network
from femnet.solvers import make_solver
from femnet.solvers.amg import MIN_ITERATIONS, STALL_FROM, AMGSolver, hopeless, iteration_bound


def strain_system(net):
    dofs, _ = bulk_dofs(net)
    K = element_system(net, dofs)
    B = strain_rhs(K.Ke, K.edofs, imposed_displacements(net, unit_strains(3)), dofs.n_dof)
    return K, B, network_rigid_body_modes(net, dofs)


def rods():
    l_c = 1.0 / 6.0
    return make_rod_network(6.0, 2.2, 2, l_b=l_c * (l_c / 0.1) ** 3, capture=0.4 * l_c,
                            min_segment=1e-4, rod_count="uniform")


def test_iteration_bound_grows_with_the_cube_root_of_the_size():
    assert iteration_bound(10) == MIN_ITERATIONS
    assert iteration_bound(8000) == 800 and iteration_bound(10 ** 6) == 4000
    assert iteration_bound(2e6) > iteration_bound(1e6)


def test_hopeless_on_a_plateau_not_on_a_steady_rate():
    steady = 0.9 ** np.arange(STALL_FROM + 1)        # 1e-10 in 219 iterations
    flat = np.concatenate([0.1 ** np.arange(6), np.full(STALL_FROM - 5, 1e-5)])
    assert not hopeless(steady, 1e-10, 300) and hopeless(steady, 1e-10, 200)
    assert hopeless(flat, 1e-10, 1e9)                # no fall over the second half: infinite
    assert not hopeless(flat[:-1], 1e-10, 1e9)       # checked only every STALL_EVERY from STALL_FROM


def test_amg_on_rods_stops_within_its_bound_with_one_line():
    K, B, modes = strain_system(rods())              # AMG-CG stalls near 1e-4 on random rods
    s = AMGSolver(K, B=modes)
    assert s.maxiter == iteration_bound(K.shape[0])
    with pytest.raises(IllConditionedError) as exc:
        s.solve(B[:, 5])
    msg = str(exc.value)
    assert "\n" not in msg and "target 1e-10" in msg and f"bound of {s.maxiter}" in msg
    stopped = int(msg.split("after ")[1].split()[0])
    assert STALL_FROM <= stopped < s.maxiter         # measured: 150 of 736


def test_amg_cap_given_ends_with_the_residual_reached():
    net = Welded(simple_cubic(5, l_b=0.05))
    K, _, modes = strain_system(net)
    f = np.zeros(K.shape[0])
    f[bulk_dofs(net)[0].trans[7, 1]] = 1.0
    with pytest.raises(IllConditionedError, match=r"in 3 iterations \(bound 3\)"):
        AMGSolver(K, B=modes, maxiter=3).solve(f)
    x, info = AMGSolver(K, B=modes).solve(f)         # converges: the residual reached is returned
    assert np.max(info.residual) <= 1e-10 and info.iterations[0] < 100


def test_auto_amg_where_the_factor_does_not_fit_says_so():
    K, B, modes = strain_system(rods())
    s = make_solver(K, ("auto", {"B": modes, "available": 1e6}))
    with pytest.raises(IllConditionedError, match="does not fit in the memory available"):
        s.solve(B[:, 5])


def test_cheaper_ordering_factors_the_order_of_fewer_flops_and_agrees(monkeypatch):
    import femnet.solvers.ordering as ordering
    from femnet.solvers.cholmod import library
    from femnet.solvers.direct import DirectSolver, _lean_factor
    K, B, _ = strain_system(Welded(simple_cubic(6, l_b=0.05)))
    ref, _ = DirectSolver(K, ordering="amd").solve(B)
    monkeypatch.setattr(ordering, "AUTO_3D_CHEAPER_MIN_DOFS", 100)
    s = DirectSolver(K)                                            # auto: cheaper in 3D
    X, info = s.solve(B)
    assert info.ordering in ("amd", "nd") and np.max(info.residual) <= 1e-10
    assert np.max(np.abs(X - ref)) <= 1e-8 * np.max(np.abs(ref))
    d = s.d
    flops = {o: _lean_factor(library(), K, d, o).flops for o in ("amd", "nd")}
    assert s.cholmod_factor.flops == min(flops.values())          # CHOLMOD's count of the kept one


def test_a_factor_that_does_not_fit_is_refused_before_the_numeric_work(monkeypatch):
    """The check reads CHOLMOD's analysis: the factor's own size, not a model."""
    import femnet.solvers.cholmod as cholmod
    from femnet.errors import FemnetError
    from femnet.solvers.direct import DirectSolver
    K, _, _ = strain_system(Welded(simple_cubic(5, l_b=0.05)))
    monkeypatch.setattr(cholmod, "CHECK_MEMORY_BYTES", 0)
    monkeypatch.setattr(cholmod, "available_bytes", lambda: 1e6)
    for order in ("amd", "cheaper"):                    # CHOLMOD's own order and the analysed pair
        with pytest.raises(FemnetError, match=r"the Cholesky factor needs .* GB .* entries by CHOLMOD's "
                                              r"analysis\), more than the 0.001 GB available: a smaller"):
            DirectSolver(K, ordering=order)
    monkeypatch.setattr(cholmod, "available_bytes", lambda: 1e12)
    assert DirectSolver(K).solve(np.ones(K.shape[0]))[1].residual[0] <= 1e-10


def test_auto_never_takes_amg_where_it_was_measured_not_to_converge():
    from femnet.solvers.auto import choose, crossover_dofs
    n = 10 * crossover_dofs(6)
    assert choose(n, 3, 6, available=1e12) == "try-amg" and choose(n, 3, 6, available=1e6) == "amg"
    assert choose(n, 3, 6, available=1e12, iterative=False) == "cholmod"
    assert choose(n, 3, 6, available=1e6, iterative=False) == "cholmod"   # refused on its analysis
