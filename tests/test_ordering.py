"""Fill-reducing orderings: nested dissection and AMD of the node graph against AMD.

Results must not depend on the ordering beyond rounding, every solve keeps
its residual guarantee, the ordering is a permutation that keeps each node's
dofs together, and nested dissection gives less fill than AMD on a large disc.
"""

import ast
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from femnet.errors import FemnetError, FloppyNetworkError
from femnet.frame.assembly import ElementSystem, element_system
from femnet.frame.dofs import make_dofs
from femnet.frame.nullspace import network_rigid_body_modes, rigid_body_modes
from femnet.frame.response import make_load, solve
from femnet.network import make_disc_network
from femnet.solvers import make_solver
from femnet.solvers.base import TOL
from femnet.solvers.direct import coupled_dofs, scaled_triplets
from femnet.solvers.ordering import (AUTO_MIN_DOFS, AUTO_ND_MIN_DOFS, dof_permutation,
                                     node_amd_permutation, node_graph, resolve_ordering)

LOADS = [("monopole", {"angle": 0}), ("monopole", {"angle": 90}), ("dipole", {})]


@pytest.fixture(scope="module")
def net2():
    """R = 2 L, ~30k dofs: above the ``auto`` threshold."""
    return make_disc_network(29.1, R=2.0, seed=0, lam=0.191)


def _X(sols):
    return np.column_stack([s.x for s in sols])


def test_resolve_ordering_by_size_and_coordinates():
    xy = np.zeros((1, 2))
    assert resolve_ordering("auto", AUTO_MIN_DOFS - 1, xy) == "amd"
    assert resolve_ordering("auto", AUTO_MIN_DOFS, xy) == "node-amd"
    assert resolve_ordering("auto", AUTO_ND_MIN_DOFS - 1, xy) == "node-amd"
    assert resolve_ordering("auto", AUTO_ND_MIN_DOFS, xy) == "nd"
    assert resolve_ordering("nd", 10, xy) == "nd"
    assert resolve_ordering("node-amd", 10, xy) == "node-amd"
    assert resolve_ordering("node-amd", 10 ** 6, None) == "amd"
    assert resolve_ordering("nd", 10 ** 6, None) == "amd"     # no positions: AMD
    assert resolve_ordering("amd", 10 ** 6, xy) == "amd"
    with pytest.raises(FemnetError, match="unknown ordering"):
        resolve_ordering("metis", 10, xy)


def test_coords_place_every_dof_at_its_node(ref_net):
    for mid in (False, True):
        dofs = make_dofs(ref_net, midpoints=mid)
        K = element_system(ref_net, dofs)
        assert K.coords.shape == (dofs.n_dof, 2)
        a, b = ref_net.segments.T
        for end, node in ((0, a), (1, b)):
            slots = dofs.elem[:, 3 * end:3 * end + 3]
            for s in range(3):
                ok = slots[:, s] >= 0
                np.testing.assert_array_equal(K.coords[slots[ok, s]], ref_net.points[node[ok]])
        if mid:
            m = 0.5 * (ref_net.points[a] + ref_net.points[b])
            for s in range(3):
                np.testing.assert_allclose(K.coords[dofs.mid[:, s]], m, rtol=0, atol=1e-15)


@pytest.mark.parametrize("permutation", [dof_permutation, node_amd_permutation])
def test_permutation_keeps_node_dofs_together(net2, permutation):
    dofs = make_dofs(net2)
    K = element_system(net2, dofs)
    perm = permutation(K.coords, *coupled_dofs(K))
    np.testing.assert_array_equal(np.sort(perm), np.arange(dofs.n_dof))
    node, indptr, indices = node_graph(K.coords, *coupled_dofs(K))
    assert node.max() + 1 == net2.n_nodes            # one graph vertex per crosslink node
    G = sp.csr_matrix((np.ones(len(indices)), indices, indptr))
    assert (G != G.T).nnz == 0 and G.diagonal().sum() == 0
    seq = node[perm]                                  # node of each eliminated dof, in order
    assert np.count_nonzero(np.diff(seq)) + 1 == net2.n_nodes   # each node one contiguous run
    within = np.diff(perm)[np.diff(seq) == 0]
    assert np.all(within > 0)                         # original order inside a node


def test_orderings_agree_to_rounding_and_meet_the_tolerance(net2):
    names = ("amd", "node-amd", "nd", "auto")
    sols = {o: solve(net2, LOADS, solver=("cholmod", {"ordering": o})) for o in names}
    assert [sols[o][0].info.ordering for o in names] == ["amd", "node-amd", "nd", "node-amd"]
    Xa = _X(sols["amd"])
    for o in ("node-amd", "nd"):
        assert np.linalg.norm(_X(sols[o]) - Xa) / np.linalg.norm(Xa) < 1e-10
        for sa, sn in zip(sols["amd"], sols[o]):
            assert abs(sn.energy - sa.energy) <= 1e-10 * abs(sa.energy)
    for o in sols:
        assert np.max(sols[o][0].info.residual) <= TOL


def test_nested_dissection_gives_less_fill_than_amd(net2):
    from femnet.bench.ordering import factor_size
    K = element_system(net2, make_dofs(net2))
    nnz_amd, flops_amd, stored_amd = factor_size(K, "amd")
    nnz_nd, flops_nd, stored_nd = factor_size(K, "nd")
    assert nnz_nd < nnz_amd and flops_nd < flops_amd and stored_nd < stored_amd
    nnz_na, flops_na, stored_na = factor_size(K, "node-amd")
    assert nnz_na < nnz_amd and flops_na < flops_amd and stored_na < stored_amd
    assert nnz_nd >= K.n_dof                      # the factor holds at least its diagonal
    assert stored_nd >= nnz_nd                    # supernodes store every nonzero


def test_scaled_lower_triplets_are_the_lower_triangle_of_DKD(ref_net):
    K = element_system(ref_net, make_dofs(ref_net))
    d = 1 / np.sqrt(K.diagonal())
    r, c, v = scaled_triplets(K, d, lower=True)
    assert np.all(r >= c)
    L = sp.csr_matrix((v, (r, c)), shape=K.shape)
    D = sp.diags(d)
    ref = sp.tril(D @ K.csr() @ D).tocsr()
    assert abs(L - ref).max() <= 1e-14 * abs(ref).max()
    out = tuple(np.zeros(K.n_lower_triplets(), t) for t in (np.int64, np.int64, float))
    K.triplets(lower=True, scale=d, out=out)     # written into given buffers: the same triplets
    assert all(np.array_equal(a, b) for a, b in zip(out, (r, c, v)))
    r0, c0, v0 = K.triplets(lower=True)          # unscaled behaviour unchanged
    L0 = sp.csr_matrix((v0, (r0, c0)), shape=K.shape)
    assert abs(L0 - sp.tril(K.csr())).max() <= 1e-14 * abs(K.csr()).max()


def _with_springs(net, K, dofs, stiffness=0.3):
    """The element system plus rotational springs between the two filaments'
    rotations at each crosslink (elements with F nonzero only at slots 2 and 5),
    built by keyword as the frame layer's callers do."""
    a, b = net.segments.T
    rot_at = {}
    for e in range(len(a)):     # test set-up only: pair up incidences per node
        for node, slot in ((a[e], 2), (b[e], 5)):
            rot_at.setdefault(node, set()).add(dofs.elem[e, slot])
    pairs = np.array([sorted(s)[:2] for s in rot_at.values() if len(s) >= 2])
    ns = len(pairs)
    F = np.zeros((ns, 3, 6))
    F[:, 0, 2], F[:, 0, 5] = 1.0, -1.0
    k = np.zeros((ns, 3))
    k[:, 0] = stiffness
    node_of = {r: n for n, s in rot_at.items() for r in s}
    edofs = np.full((ns, 6), -1)
    edofs[:, 2], edofs[:, 5] = pairs[:, 0], pairs[:, 1]
    for j, col in ((0, 0), (1, 1)):     # translations of the node in slots 0, 1 (and 3, 4)
        tr = dofs.trans[[node_of[p] for p in pairs[:, 0]], j]
        edofs[:, col], edofs[:, col + 3] = tr, tr
    t = np.tile([1.0, 0.0], (ns, 1))
    return ElementSystem(F=np.concatenate([K.F, F]), k=np.concatenate([K.k, k]),
                         t=np.concatenate([K.t, t]),
                         lengths=np.concatenate([K.lengths, np.ones(ns)]),
                         edofs=np.concatenate([K.edofs, edofs]), n_dof=K.n_dof,
                         coords=K.coords)


def test_extra_spring_elements_with_both_orderings(net2):
    dofs = make_dofs(net2)
    K = _with_springs(net2, element_system(net2, dofs), dofs)
    B = np.column_stack([make_load(net2, dofs, s, K).rhs for s in LOADS[:2]])
    Xa, ia = make_solver(K, ("cholmod", {"ordering": "amd"})).solve(B)
    Xn, inf = make_solver(K, ("cholmod", {"ordering": "nd"})).solve(B)
    Xm, inm = make_solver(K, ("cholmod", {"ordering": "node-amd"})).solve(B)
    assert (ia.ordering, inf.ordering, inm.ordering) == ("amd", "nd", "node-amd")
    assert np.linalg.norm(Xn - Xa) / np.linalg.norm(Xa) < 1e-10
    assert np.linalg.norm(Xm - Xa) / np.linalg.norm(Xa) < 1e-10
    R = B - K.csr() @ Xn                                  # independent product
    assert np.linalg.norm(R) <= 1e-8 * np.linalg.norm(B)
    # the springs change the answer: they are really in the factorization
    X0, _ = make_solver(element_system(net2, dofs), ("cholmod", {"ordering": "nd"})).solve(B)
    assert np.linalg.norm(X0 - Xn) > 1e-6 * np.linalg.norm(Xn)


def test_scipy_matrix_without_coords_uses_amd(ref_net):
    dofs = make_dofs(ref_net)
    K = element_system(ref_net, dofs)
    b = make_load(ref_net, dofs, LOADS[0], K).rhs
    x1, i1 = make_solver(K.csr(), ("cholmod", {"ordering": "nd"})).solve(b)
    x2, i2 = make_solver(K, ("cholmod", {"ordering": "nd"})).solve(b)
    assert (i1.ordering, i2.ordering) == ("amd", "nd")
    assert np.linalg.norm(x1 - x2) / np.linalg.norm(x2) < 1e-10


def test_floppy_mechanism_is_caught_under_nested_dissection():
    from tests.conftest import frame_network
    pts = [[0, 0], [0, 1], [1, 1], [1, 0]]
    net = frame_network(pts, [[0, 1], [1, 2], [2, 3]], pinned=[0, 3], kappa=1e-6, origin=1)
    with pytest.raises(FloppyNetworkError):
        solve(net, [("monopole", {"angle": 0})], solver=("cholmod", {"ordering": "nd"}))


def test_array_rigid_body_modes_span_the_null_space(ref_net):
    dofs = make_dofs(ref_net, pinned=False)
    K = element_system(ref_net, dofs)
    B = rigid_body_modes(ref_net.points, dofs.trans, np.arange(dofs.n_trans, dofs.n_dof),
                         dofs.n_dof)
    np.testing.assert_array_equal(B, network_rigid_body_modes(ref_net, dofs))
    KB = K @ B
    assert np.linalg.norm(KB) <= 1e-9 * np.linalg.norm(K.diagonal()) * np.linalg.norm(B)
    assert np.linalg.matrix_rank(B) == 3


def test_solver_base_imports_no_solver_module():
    tree = ast.parse(Path("femnet/solvers/base.py").read_text())
    names = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    names += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not [m for m in names if m and m.startswith("femnet.solvers.")]
    with pytest.raises(FemnetError, match="unknown solver"):
        make_solver(sp.eye(3), ("nonsense", {}))


def test_cli_solve_ordering_flag(tmp_path, net2):
    from femnet.io.npz import load_solution, save_network
    path = tmp_path / "net.npz"
    save_network(path, net2)
    out = {}
    for o in ("amd", "nd"):
        dst = tmp_path / f"{o}.npz"
        p = subprocess.run([sys.executable, "-m", "femnet", "solve", str(path), "--ordering", o,
                            "-o", str(dst)], capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        out[o] = load_solution(dst)[1]
    ua, un = (np.asarray(out[o]["displacement"]) for o in ("amd", "nd"))
    assert np.linalg.norm(un - ua) / np.linalg.norm(ua) < 1e-10
    p = subprocess.run([sys.executable, "-m", "femnet", "solve", str(path), "--ordering", "x"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "invalid choice" in p.stderr


def test_bench_ordering_reports_both_orderings(capsys):
    from femnet.cli import main
    import json
    assert main(["bench", "ordering", "--radii", "0.6", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["ordering"]
    assert [r["ordering"] for r in rows] == ["amd", "nd"]
    for r in rows:
        assert "error" not in r, r
        assert r["nnz_L_M"] * 1e6 >= r["dofs"] and r["flops_G"] > 0
        assert r["residual"] <= TOL and r["peak_rss_MB"] > 0
    assert main(["bench", "ordering", "--radii", "-1"]) == 2


def test_cli_bulk_ordering_flag(capsys):
    from femnet.cli import main
    vals = {}
    for o in ("amd", "nd"):
        assert main(["bulk", "--box", "3", "-n", "1", "--seed", "3", "--csv", "--ordering", o]) == 0
        head, row = capsys.readouterr().out.strip().splitlines()[:2]
        vals[o] = np.array([float(x) for x in row.split(",")[1:]])
    assert np.all(np.isfinite(vals["amd"]))
    np.testing.assert_allclose(vals["nd"], vals["amd"], rtol=1e-8)


def test_bench_amg_row_reports_its_convergence():
    from femnet.bench.ordering import _one_amg
    row = _one_amg(0.6, 0, 30)
    assert row["iterations"] == 30 and 0 < row["residual"] < 1
    assert row["iterations_to_1e-10"] > 30 and row["setup_s"] > 0 and row["peak_rss_MB"] > 0
