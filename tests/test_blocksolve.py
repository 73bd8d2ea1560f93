"""Many-column CHOLMOD solves on cvxopt's factor (the fallback of femnet's own binding), the forward-solve certificate
of the energy-norm residual, and the chunked element-form product."""

import numpy as np
import pytest
import scipy.sparse.linalg as spla

import femnet.frame.assembly as assembly
import femnet.solvers.blocksolve as blocksolve
from femnet.frame.assembly import element_system
from femnet.frame.dofs import make_dofs
from femnet.network import make_disc_network
from femnet.solvers import make_solver
from femnet.solvers.direct import DirectSolver


@pytest.fixture(scope="module")
def system():
    net = make_disc_network(L_over_lc=29.1, R=1.0, seed=3, lam=0.191)
    return element_system(net, make_dofs(net))


def test_block_solver_loads_here():
    # cvxopt's wheel ships its libcholmod: the fast path must be live on this platform
    assert blocksolve.block_solver(None) is not None


def test_block_and_column_paths_agree(system, monkeypatch):
    import femnet.solvers.direct as direct
    monkeypatch.setattr(direct, "_lean_library", lambda n, K: None)    # cvxopt's interface
    B = np.random.default_rng(0).standard_normal((system.n_dof, 5))
    X1, info1 = make_solver(system, ("cholmod", {})).solve(B)
    monkeypatch.setattr(blocksolve, "block_solver", lambda F: None)
    X2, info2 = make_solver(system, ("cholmod", {})).solve(B)
    np.testing.assert_allclose(X1, X2, rtol=0, atol=1e-9 * np.abs(X2).max())
    assert np.max(info1.residual) <= 1e-10 and np.max(info2.residual) <= 1e-10


def test_forward_solve_gives_the_energy_norm(system):
    from cvxopt import cholmod
    from femnet.solvers.direct import cholmod_matrix, cholmod_symbolic
    d = 1 / np.sqrt(system.diagonal())
    A = cholmod_matrix(system, d)
    F = cholmod_symbolic(A)
    cholmod.numeric(A, F)
    bs = blocksolve.block_solver(F)
    b = np.random.default_rng(1).standard_normal((system.n_dof, 3))
    W, X = bs.forward(F, b), bs.solve(F, b)
    np.testing.assert_allclose(np.sum(W ** 2, axis=0), np.sum(b * X, axis=0), rtol=1e-10)
    p = bs.permutation(F)
    assert np.array_equal(np.sort(p), np.arange(system.n_dof))


def test_reported_residual_is_the_energy_norm_error(system):
    """The certificate equals an independent r^T K^-1 r (SuperLU on the assembled K)."""
    f = np.random.default_rng(2).standard_normal(system.n_dof)
    solver = DirectSolver(system, tol=1.0)          # keep the first solve as it is
    x, info = solver.solve(f)
    K = system.csr().tocsc()
    r = f - system @ x          # the element form: an assembled K x rounds above this residual
    e = spla.splu(K).solve(r)
    ref = np.sqrt(abs(r @ e) / (f @ x))
    assert info.residual[0] == pytest.approx(ref, rel=1e-2)
    assert 0 < info.residual[0] < 1e-6


def test_chunked_product_equals_assembled_matrix(monkeypatch):
    net = make_disc_network(L_over_lc=29.1, R=0.7, seed=4, lam=0.191)
    monkeypatch.setattr(assembly, "_PRODUCT_CHUNK", 37)
    monkeypatch.setattr(assembly, "_PRODUCT_CHUNKS", 10 ** 6)
    s = element_system(net, make_dofs(net))
    assert len(s._scatter_chunks) > 10
    X = np.random.default_rng(3).standard_normal((s.n_dof, 4))
    ref = s.csr() @ X
    np.testing.assert_allclose(s @ X, ref, rtol=0, atol=1e-13 * np.abs(ref).max())
    np.testing.assert_allclose(s @ X[:, 1], ref[:, 1], rtol=0, atol=1e-13 * np.abs(ref).max())


def test_threads_solve_as_serial(system):
    """ctypes releases the GIL: concurrent solves (Dask threads) keep their own cholmod_common."""
    from concurrent.futures import ThreadPoolExecutor
    B = np.random.default_rng(4).standard_normal((system.n_dof, 6))
    solvers = [make_solver(system, ("cholmod", {})) for _ in range(4)]
    serial = [s.solve(B)[0] for s in solvers]
    with ThreadPoolExecutor(4) as ex:
        parallel = list(ex.map(lambda s: s.solve(B)[0], solvers))
    for a, b in zip(serial, parallel):
        assert np.array_equal(a, b)
