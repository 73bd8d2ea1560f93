"""femnet's own CHOLMOD binding (femnet.solvers.cholmod): solves against dense
algebra, the layout check, the permuted input, and the same solutions as
cvxopt's interface to rounding."""

import numpy as np
import pytest
import scipy.sparse as sp

import femnet.solvers.cholmod as cholmod
import femnet.solvers.direct as direct
from femnet.errors import FloppyNetworkError
from femnet.frame.assembly import element_system
from femnet.frame.dofs import make_dofs
from femnet.network import make_disc_network
from femnet.solvers import make_solver
from femnet.solvers.ordering import metis_nested_dissection, node_graph


@pytest.fixture(scope="module")
def system():
    net = make_disc_network(L_over_lc=29.1, R=1.5, seed=4, lam=0.191)
    return element_system(net, make_dofs(net))


def _spd(n, seed):
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=4.0 / n, random_state=rng)
    return (A + A.T + sp.identity(n) * 10.0).tocsc(), rng


def _lower(M):
    S = sp.tril(M).tocsc()
    S.indices, S.indptr = S.indices.astype(np.int32), S.indptr.astype(np.int32)
    return S


def test_library_loads_here():
    # cvxopt's wheel ships its libcholmod: the lean path must be live on this platform
    assert cholmod.library() is not None


@pytest.mark.parametrize("given", [False, True])
def test_solve_and_forward_against_dense(given):
    A, rng = _spd(300, 1)
    p = rng.permutation(300).astype(np.int32) if given else None
    F = cholmod.library().factor(_lower(A[p][:, p] if given else A), p)
    B = rng.standard_normal((300, 7))
    X = F.solve(B)
    np.testing.assert_allclose(X, np.linalg.solve(A.toarray(), B), rtol=1e-11, atol=1e-13)
    W = F.forward(B)
    np.testing.assert_allclose(np.sum(W ** 2, axis=0), np.sum(B * X, axis=0), rtol=1e-11)
    assert np.array_equal(np.sort(F.perm), np.arange(300))
    if given:
        assert np.array_equal(F.perm, p)
    # written into B's own memory when asked
    Bf = np.asfortranarray(B.copy())
    Y = F.solve(Bf, overwrite=True)
    assert Y is Bf and np.allclose(Y, X, rtol=1e-13, atol=0)
    # flops and nnz(L) are CHOLMOD's counts: at least the diagonal
    assert F.lnz >= 300 and F.flops >= 300


def test_not_positive_definite_is_reported():
    A, _ = _spd(50, 2)
    A = A - sp.identity(50) * 30.0
    with pytest.raises(cholmod.FactorError) as err:
        cholmod.library().factor(_lower(A))
    assert err.value.status == cholmod.NOT_POSDEF


def test_layout_mismatch_falls_back(monkeypatch):
    """A cholmod_common whose defaults do not read back disables the binding."""
    monkeypatch.setitem(cholmod._DEFAULTS, "grow2", 6)
    cholmod.library.cache_clear()
    try:
        assert cholmod.library() is None
    finally:
        monkeypatch.undo()
        cholmod.library.cache_clear()
    assert cholmod.library() is not None


def test_permuted_lower_matches_scipy():
    A, rng = _spd(200, 3)
    p = rng.permutation(200).astype(np.int32)
    S = direct._permuted_lower(_lower(A), p)
    ref = sp.tril(A[p][:, p]).tocsc()
    assert S.indices.dtype == np.int32 and S.indptr.dtype == np.int32
    assert abs(S - ref).max() == 0 and S.nnz == ref.nnz


@pytest.mark.parametrize("ordering", ["nd", "amd"])
def test_lean_and_cvxopt_paths_agree(system, monkeypatch, ordering):
    """The same network, the same loads: femnet's binding and cvxopt's interface
    give the same displacements to rounding, both certified to 1e-10."""
    B = np.random.default_rng(5).standard_normal((system.n_dof, 4))
    X1, info1 = make_solver(system, ("cholmod", {"ordering": ordering})).solve(B)
    monkeypatch.setattr(direct, "_lean_library", lambda n, K: None)
    X2, info2 = make_solver(system, ("cholmod", {"ordering": ordering})).solve(B)
    assert info1.ordering == info2.ordering == ordering
    np.testing.assert_allclose(X1, X2, rtol=0, atol=1e-9 * np.abs(X2).max())
    assert max(info1.residual.max(), info2.residual.max()) <= 1e-10


def test_lean_path_in_a_thread_and_inline_agree(system, monkeypatch):
    B = np.random.default_rng(6).standard_normal(system.n_dof)
    monkeypatch.setattr(direct, "OVERLAP_MIN_DOFS", 0)          # METIS in a thread
    x1, _ = make_solver(system, ("cholmod", {"ordering": "nd"})).solve(B)
    monkeypatch.setattr(direct, "OVERLAP_MIN_DOFS", 10**9)      # inline
    x2, _ = make_solver(system, ("cholmod", {"ordering": "nd"})).solve(B)
    np.testing.assert_array_equal(x1, x2)


def test_floppy_network_refused_by_the_lean_path(system):
    # a stiffness with one dof's coupling removed entirely but a tiny diagonal:
    # positive diagonal, indefinite matrix -> floppy, one line
    K = system.csr().tolil()
    K[0, 0] = -K[0, 0]
    K[0, 0] = abs(K[0, 0]) * 1e-30
    K = K.tocsr()
    K[1, 0] = K[0, 1] = 1e3 * np.sqrt(K[1, 1])
    with pytest.raises(FloppyNetworkError):
        make_solver(K, ("cholmod", {})).solve(np.ones(system.n_dof))


def test_metis_through_ctypes_matches_pymetis(system):
    import pymetis
    node, indptr, indices = node_graph(system.coords, *direct.coupled_dofs(system))
    w = np.bincount(node)
    ours = metis_nested_dissection(indptr, indices, w)
    idx = pymetis.zero_copy_dtype()
    ref, _ = pymetis.nested_dissection(pymetis.CSRAdjacency(indptr.astype(idx), indices.astype(idx)),
                                       vweights=w.astype(idx))
    assert np.array_equal(ours, np.asarray(ref))


def test_error_in_the_metis_thread_is_reraised(system, monkeypatch):
    def boom(*args):
        raise ValueError("inside the thread")
    monkeypatch.setattr(direct, "OVERLAP_MIN_DOFS", 0)          # METIS in a thread
    monkeypatch.setattr(direct, "dof_permutation", boom)
    with pytest.raises(ValueError, match="inside the thread"):
        make_solver(system, ("cholmod", {"ordering": "nd"}))


def test_too_large_for_32_bits_falls_back_to_cvxopt(system, monkeypatch):
    """CHOLMOD's TOO_LARGE (a factor beyond 32-bit indices) moves the factor to
    cvxopt's 64-bit interface, with the same certified solution."""
    def too_large(self, S, perm=None, permute=None, keep_pattern=False):
        raise cholmod.FactorError(cholmod.TOO_LARGE, "problem too large")
    b = np.random.default_rng(7).standard_normal(system.n_dof)
    x1, _ = make_solver(system, ("cholmod", {})).solve(b)
    monkeypatch.setattr(cholmod.Library, "factor", too_large)
    solver = make_solver(system, ("cholmod", {}))
    assert solver.cholmod_factor is None
    x2, info = solver.solve(b)
    np.testing.assert_allclose(x2, x1, rtol=0, atol=1e-9 * np.abs(x1).max())
    assert info.residual.max() <= 1e-10


@pytest.mark.parametrize("min_dofs", [10 ** 9, 0])          # CHOLMOD's AMD; the node-graph AMD
def test_pattern_factor_against_dense(monkeypatch, min_dofs):
    # Newton's fixed-pattern factors: K + diag(shift) for systems of one dof pattern (a
    # fixed dof, signed weights), each solve against numpy's dense solve, the later
    # ones refactored on the first analysis; an indefinite one refused as floppy
    monkeypatch.setattr(direct, "AUTO_MIN_DOFS", min_dofs)
    rng = np.random.default_rng(3)
    e, n = 40, 30
    edofs = np.array([rng.permutation(n)[:6] for _ in range(e)])     # distinct dofs per element
    edofs[0, 4] = -1
    F = rng.standard_normal((e, 3, 6))

    def system(k):
        from femnet.frame.assembly import ElementSystem
        return ElementSystem(F, k, np.ones((e, 2)), np.ones(e), edofs, n)

    pf = direct.pattern_factor(system(np.ones((e, 3))))
    for seed, lo in ((0, 0.5), (1, -0.05), (2, 0.1)):
        K = system(np.random.default_rng(seed).uniform(lo, 1.0, (e, 3)))
        shift = np.full(n, 0.3)
        A = K.csr().toarray() + np.diag(shift)
        b = rng.standard_normal(n)
        x = pf.solver(K, shift)(b)
        assert np.linalg.norm(x - np.linalg.solve(A, b)) <= 1e-10 * np.linalg.norm(x)
    assert pf.factor.ordering == ("amd" if min_dofs else "given")
    with pytest.raises(FloppyNetworkError):
        pf.solver(system(-np.ones((e, 3))), np.full(n, 1e-3))
