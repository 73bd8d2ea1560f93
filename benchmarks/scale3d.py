"""3D random rods at scale (docs/3d.md, "Speed and scale"): the cost of the
direct path against the dofs, and the 10^6-dof solve.

    python benchmarks/scale3d.py analyse --cases 6:2.2:0.05 6:3:0.05 6:8.7:0.2 ...
    python benchmarks/scale3d.py solve --cases 6:8.7:0.2        # the 10^6-dof benchmark

A case ``L/l_c:box:D`` is ``make_rod_network(L/l_c, box, seed 1, lam=0.2 L,
capture=D l_c, min_segment=1e-4)`` with the bulk tensor's dofs (one node per
cluster pinned, spins removed).

``analyse``: CHOLMOD's symbolic analysis of the scaled matrix (no factor) in
its own AMD order (plain CHOLMOD on the same matrix, the anchor) and in
METIS's nested dissection of the node graph (femnet's ``nd``): flops and
the factor's entries (8 bytes each); ``inf`` where the AMD factor outgrows
32-bit indices.  Cheap: the matrix and the analysis only.

``solve``: ``femnet bulk --dim 3 --L-over-lc .. --box .. --capture .. -n 1``
in a child process (its wall time and peak RSS, ``ru_maxrss`` of the
children), beside the memory guard's estimate
(:func:`femnet.solvers.memory.solver_bytes` with :func:`~femnet.solvers.memory.rods_fill`).
Every network of random rods has hung clusters, so the six strains are
solved on the regularised factor after the plain factor's probe finds them:
two factorizations (docs/3d.md, "Bulk elasticity").  Check ``free -g``
before a run above ~6 GB.
"""

import argparse
import json
import resource
import subprocess
import sys
import time


def parse(case):
    lc, box, D = (float(x) for x in case.split(":"))
    return lc, box, D


def analyse(case):
    import numpy as np
    import scipy.sparse as sp
    from femnet.bulk.tensor import bulk_dofs
    from femnet.frame.assembly import element_system
    from femnet.network.rods3d import make_rod_network
    from femnet.solvers.cholmod import FactorError, library
    from femnet.solvers.direct import _permuted_lower, coupled_dofs, scaled_triplets
    from femnet.solvers.ordering import dof_permutation
    lc, box, D = parse(case)
    t0 = time.perf_counter()
    net = make_rod_network(lc, [box] * 3, 1, lam=0.2, capture=D / lc, min_segment=1e-4)
    t_gen = time.perf_counter() - t0
    dofs, _ = bulk_dofs(net)
    K = element_system(net, dofs)
    d = 1.0 / np.sqrt(K.diagonal())
    r, c, v = scaled_triplets(K, d, lower=True)
    S = sp.csc_matrix((v, (r.astype(np.int32), c.astype(np.int32))), shape=K.shape)
    S.indices, S.indptr = S.indices.astype(np.int32), S.indptr.astype(np.int32)
    del r, c, v
    lib = library()

    def an(M, natural):
        try:
            fl, _, stored = lib.analyze(M, natural)
            return fl, stored
        except FactorError:
            return float("inf"), float("inf")
    amd = an(S, False)
    perm = dof_permutation(K.coords, *coupled_dofs(K)).astype(np.int32)
    nd = an(_permuted_lower(S, perm), True)
    return dict(case=case, rods=len(net.filament_tangent), nodes=net.n_nodes, dofs=dofs.n_dof,
                nnz_lower=int(S.nnz), t_generate=round(t_gen, 1),
                amd_flops=amd[0], amd_gb=8e-9 * amd[1], nd_flops=nd[0], nd_gb=8e-9 * nd[1])


def solve(case):
    from femnet.guard import box_dofs
    from femnet.solvers.memory import rods_fill, solver_bytes
    lc, box, D = parse(case)
    est = solver_bytes(box_dofs(lc, [box] * 3, 1.0, D / lc), "cholmod", 3, rods_fill(lc, D))
    cmd = [sys.executable, "-m", "femnet", "bulk", "--dim", "3", "--L-over-lc", str(lc), "--box", str(box),
           "--capture", str(D / lc), "--lambda-over-L", "0.2", "-n", "1", "--csv"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
    return dict(case=case, wall_s=round(wall, 1), peak_gb=round(peak / 1e9, 2),
                estimate_gb=round(est / 1e9, 2), status=r.returncode,
                output=(r.stdout.strip().splitlines() or [""])[-1], error=r.stderr.strip()[-300:])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mode", choices=["analyse", "solve"])
    ap.add_argument("--cases", nargs="+", default=["6:2.2:0.05", "6:3:0.05"])
    a = ap.parse_args()
    for case in a.cases:          # solve: the peak is the largest child so far: one case a call
        print(json.dumps(analyse(case) if a.mode == "analyse" else solve(case)), flush=True)


if __name__ == "__main__":
    main()
