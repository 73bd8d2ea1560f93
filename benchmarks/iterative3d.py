"""Iterative solves of 3D random rods against the direct factor (docs/3d.md,
"An iterative path for fibre networks"): CG iterations to the relative
residual 1e-10 (or where it stops) against the bending-to-stretching ratio
``kappa / (mu L^2) = (l_b / L)^2``, the density and the size.

    python benchmarks/iterative3d.py [--cases 6:2.2:1e-2 8:2.2:1e-3 ...] [--maxiter 300] [--methods sa node-sa gamg]

A case ``L/l_c:box:l_b`` is ``make_rod_network(L/l_c, box, seed 1, l_b=l_b)``
(tied crosslinks, capture 0.05 l_c, min_segment 1e-4) with the dofs of the
bulk tensor (one node per cluster pinned, spins removed); the right-hand
side is its xy shear (:mod:`femnet.bulk.strain`, consistent with the zero
modes of hung clusters, so CG applies).  Methods, all preconditioning CG on
the diagonally scaled matrix with the six rigid-body modes as near-null
space (:func:`femnet.frame.nullspace.network_rigid_body_modes`):

* ``sa``: pyamg smoothed aggregation on the dofs (femnet's ``amg`` solver);
* ``node-sa``: the same with the first level aggregated by node blocks (every
  dof of a crosslink node, its translations and each fibre's rotation, in one
  aggregate: pyamg's standard aggregation of the node graph, passed as
  ``predefined``), so each aggregate's tentative prolongator holds the 6
  rigid modes of its nodes;
* ``gamg``: PETSc's GAMG (petsc4py, one process).

The direct column is CHOLMOD (ordering ``auto``) on ``K + 1e-12 diag K``
(the regularised factor the bulk tensor uses on these networks): factor and
solve seconds.  Each CG is capped at ``--maxiter`` iterations; "rate" is the
mean residual reduction per iteration over the second half of the history.
"""

import argparse
import json
import time

import numpy as np
import scipy.sparse as sp

CASES = ["6:2.2:1e-2", "6:2.2:1e-3", "6:2.2:1e-4", "8:2.2:1e-3", "6:3:1e-3"]


def system(case):
    from femnet.bulk.strain import imposed_displacements, strain_rhs, unit_strains
    from femnet.bulk.tensor import bulk_dofs
    from femnet.frame.assembly import element_system
    from femnet.frame.nullspace import network_rigid_body_modes
    from femnet.network.rods3d import make_rod_network
    lc, box, l_b = (float(x) for x in case.split(":"))
    net = make_rod_network(lc, box, 1, l_b=l_b, min_segment=1e-4)
    dofs, _ = bulk_dofs(net)
    K = element_system(net, dofs)
    b = strain_rhs(K.Ke, K.edofs, imposed_displacements(net, unit_strains(3)), dofs.n_dof)[:, 5]
    return K, b, network_rigid_body_modes(net, dofs)


def rate(h):
    h = np.asarray(h)
    k = len(h) - 1
    return float((h[k] / h[k // 2]) ** (1.0 / max(k - k // 2, 1)))


def pyamg_cg(K, b, B, maxiter, node_blocks):
    import pyamg
    from femnet.solvers.ordering import node_graph
    from femnet.solvers.direct import coupled_dofs
    t0 = time.perf_counter()
    A = sp.csr_matrix(K.csr())
    d = 1.0 / np.sqrt(A.diagonal())
    As = (sp.diags(d) @ A @ sp.diags(d)).tocsr()
    opts = dict(symmetry="symmetric", strength="symmetric",
                presmoother=("gauss_seidel", {"sweep": "symmetric"}),
                postsmoother=("gauss_seidel", {"sweep": "symmetric"}), max_coarse=500,
                coarse_solver="splu")
    if node_blocks:
        node, indptr, indices = node_graph(K.coords, *coupled_dofs(K))
        G = sp.csr_matrix((np.ones(len(indices)), indices, indptr), shape=(len(indptr) - 1,) * 2)
        agg = pyamg.aggregation.standard_aggregation(G + sp.identity(G.shape[0], format="csr"))[0]
        AggOp = sp.csr_matrix((np.ones(len(node)), (np.arange(len(node)), agg.indices[node])),
                              shape=(len(node), agg.shape[1]))
        opts["aggregate"] = [("predefined", {"AggOp": AggOp})] + ["standard"] * 20
    ml = pyamg.smoothed_aggregation_solver(As, B=B / d[:, None], **opts)
    setup = time.perf_counter() - t0
    h = []
    t0 = time.perf_counter()
    ml.solve(b * d, tol=1e-10, maxiter=maxiter, accel="cg", residuals=h)
    return dict(setup=setup, solve=time.perf_counter() - t0, iterations=len(h) - 1,
                residual=float(h[-1] / h[0]), rate=rate(h), levels=len(ml.levels))


def gamg_cg(K, b, B, maxiter):
    from femnet.solvers.petsc import petsc
    PETSc = petsc()
    A = sp.csr_matrix(K.csr())
    d = 1.0 / np.sqrt(A.diagonal())
    As = (sp.diags(d) @ A @ sp.diags(d)).tocsr()
    t0 = time.perf_counter()
    M = PETSc.Mat().createAIJ(size=As.shape, csr=(As.indptr.astype(PETSc.IntType),
                                                  As.indices.astype(PETSc.IntType), As.data))
    M.setOption(PETSc.Mat.Option.SPD, True)
    Q = np.linalg.qr(B / d[:, None])[0]
    vecs = []
    for j in range(Q.shape[1]):
        w = M.createVecRight()
        w.setArray(Q[:, j])
        vecs.append(w)
    M.setNearNullSpace(PETSc.NullSpace().create(vectors=vecs))
    ksp = PETSc.KSP().create()
    ksp.setOperators(M)
    ksp.setType("cg")
    ksp.getPC().setType("gamg")
    ksp.setTolerances(rtol=1e-10, atol=0.0, max_it=maxiter)
    ksp.setConvergenceHistory()
    ksp.setUp()
    setup = time.perf_counter() - t0
    x, rhs = M.createVecRight(), M.createVecLeft()
    rhs.setArray(b * d)
    t0 = time.perf_counter()
    ksp.solve(rhs, x)
    h = ksp.getConvergenceHistory()
    r = (As @ x.getArray() - b * d)
    return dict(setup=setup, solve=time.perf_counter() - t0, iterations=ksp.getIterationNumber(),
                residual=float(np.linalg.norm(r) / np.linalg.norm(b * d)), rate=rate(h))


def direct(K, b):
    from femnet.solvers import make_solver
    A = K.csr() + sp.diags(1e-12 * K.diagonal())
    A.coords = K.coords
    t0 = time.perf_counter()
    s = make_solver(A, ("cholmod", {"check_floppy": False, "tol": np.inf, "max_refine": 0}))
    t1 = time.perf_counter()
    s.solve(b)
    return dict(factor=t1 - t0, solve=time.perf_counter() - t1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", nargs="+", default=CASES)
    ap.add_argument("--methods", nargs="+", default=["sa", "node-sa", "gamg"])
    ap.add_argument("--maxiter", type=int, default=300)
    ap.add_argument("--no-direct", action="store_true")
    a = ap.parse_args()
    for case in a.cases:
        K, b, B = system(case)
        row = dict(case=case, dofs=K.shape[0])
        if not a.no_direct:
            row["direct"] = direct(K, b)
        for m in a.methods:
            row[m] = gamg_cg(K, b, B, a.maxiter) if m == "gamg" else pyamg_cg(K, b, B, a.maxiter, m == "node-sa")
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
