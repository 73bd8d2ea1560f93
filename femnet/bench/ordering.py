"""Fill-reducing orderings against CHOLMOD's AMD, and the direct path against a bare factor.

``ordering`` runs each (R, ordering) in a fresh process, so that its peak
memory is its own: the factor's size (nnz(L), flops), the time of each
factor stage inside :func:`~femnet.frame.response.solve`, the whole
network and, in the same process, a plain CHOLMOD (AMD) factor + 3-column
solve of the same stiffness.  ``targets`` measures the two ratios of issue 12
(``femnet solve`` at R = 5 L, ``femnet ensemble`` at R = L) in one process each,
through the library calls those commands make.
"""

import json
import subprocess
import sys
import time

import numpy as np

#: the orderings compared (and AMG-CG with rigid-body modes from ``AMG_FROM_R`` on)
METHODS = ("amd", "nd")
AMG_FROM_R = 10
#: CG iterations the AMG row runs (a full 1e-10 solve of three loads at R = 10 L
#: did not finish in 25 minutes on the shared sandbox)
AMG_MAXITER = 150


def ordering(radii=(1, 2, 3, 5), seed=0, repeat=3):
    """One row per (R, ordering): factor size, stage times, peak memory; from
    R = ``AMG_FROM_R`` on also a bounded AMG-CG row (:func:`_one_amg`)."""
    rows = []
    for R in radii:
        for m in METHODS:
            rows.append(_fresh("_one_ordering", R, seed, m, repeat))
        if R >= AMG_FROM_R:
            rows.append(_fresh("_one_amg", R, seed, AMG_MAXITER))
    return rows


def _fresh(fn, *args):
    """``fn(*args)`` of this module in a fresh interpreter; its JSON row."""
    code = (f"import json\nfrom femnet.bench.ordering import {fn}\n"
            f"print(json.dumps({fn}(*{args!r})))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if p.returncode:
        return {"args": list(args), "error": (p.stderr.strip().splitlines() or ["?"])[-1][:80]}
    return json.loads(p.stdout.strip().splitlines()[-1])


def _peak_mb():
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _one_ordering(R, seed, method, repeat):
    from femnet.bench.reference import LOADS, REF, bare_cvxopt
    from femnet.frame.loads import make_load
    from femnet.frame.response import solve
    from femnet.network import make_disc_network
    from femnet.timing import record

    t0 = time.perf_counter()
    net = make_disc_network(R=R, seed=seed, **REF)
    t_gen = time.perf_counter() - t0
    solver = ("cholmod", {"ordering": method})
    runs, peak = [], None
    for _ in range(repeat):
        sols = None                          # the previous run's memory is not counted
        with record() as t:
            t1 = time.perf_counter()
            sols = solve(net, LOADS, solver=solver)
            t["whole"] = time.perf_counter() - t1
        runs.append(t)
        peak = peak or _peak_mb()            # generation + one whole solve
    med = {k: float(np.median([r.get(k, 0.0) for r in runs])) for k in runs[0]}
    row = {"R": R, "ordering": method, "dofs": sols[0].dofs.n_dof,
           "generate_s": t_gen, "whole_s": med["whole"], "peak_rss_MB": peak,
           "residual": float(max(np.max(s.info.residual) for s in sols))}
    K, dofs = sols[0].system, sols[0].dofs
    row.update({f"{k}_s": med.get(k, 0.0) for k in ("metis", "ordering", "symbolic", "numeric", "solve")})
    nnz, flops, stored = factor_size(K, method)
    row.update(nnz_L_M=nnz / 1e6, stored_L_M=stored / 1e6, flops_G=flops / 1e9)
    B = np.column_stack([make_load(net, dofs, spec, K).rhs for spec in LOADS])
    bare = float(np.median([bare_cvxopt(K, B) for _ in range(repeat)]))
    row.update(bare_amd_s=bare, whole_over_bare=med["whole"] / bare)
    return row


def _one_amg(R, seed, maxiter):
    """AMG-CG (rigid-body near-null space, :class:`~femnet.solvers.amg.AMGSolver`)
    on the parallel monopole: hierarchy setup, ``maxiter`` CG iterations, the
    scaled residual they reach and the iterations a 1e-10 solve would need at
    the rate of the last 50 (geometric extrapolation), peak memory."""
    from femnet.bench.reference import LOADS, REF
    from femnet.frame.loads import make_load
    from femnet.frame.nullspace import network_rigid_body_modes
    from femnet.frame.response import compile_model
    from femnet.network import make_disc_network
    from femnet.solvers.amg import AMGSolver

    net = make_disc_network(R=R, seed=seed, **REF)
    fm = compile_model(net)
    dofs, K = fm.dofs, fm.system
    b = make_load(net, dofs, LOADS[0], K).rhs
    t0 = time.perf_counter()
    s = AMGSolver(K, B=network_rigid_body_modes(net, dofs))
    t_setup = time.perf_counter() - t0
    hist = []
    t0 = time.perf_counter()
    s.ml.solve(b * s.d, tol=1e-10, maxiter=maxiter, accel="cg", residuals=hist)
    t_cg = time.perf_counter() - t0
    h = np.array(hist) / hist[0]
    its = len(h) - 1
    k = min(50, its)
    rate = (h[-1] / h[-1 - k]) ** (1 / k)
    need = its + (np.log(1e-10 / h[-1]) / np.log(rate) if h[-1] > 1e-10 and rate < 1 else 0)
    return {"R": R, "ordering": "amg-cg", "dofs": dofs.n_dof, "setup_s": t_setup,
            "iterations": its, "cg_s": t_cg, "s_per_iteration": t_cg / its,
            "residual": float(h[-1]), "iterations_to_1e-10": float(need),
            "peak_rss_MB": _peak_mb()}


def factor_size(K, method):
    """``(nnz(L), flops, stored)`` of the CHOLMOD factor of ``K`` in
    ``method``'s order, as the solver builds it: CHOLMOD's own counts
    (flops = sum over columns of (column count)^2, before amalgamation) and
    the entries its supernodes store."""
    from femnet.solvers.direct import DirectSolver
    F = DirectSolver(K, ordering=method, check_floppy=False).cholmod_factor
    if F is None:
        raise RuntimeError("femnet's CHOLMOD binding is not available here")
    return int(F.lnz), float(F.flops), int(F.stored)


def targets(seed=0, repeat=5, n=100):
    """Issue 12's ratios, each measured in one fresh process:
    ``femnet solve`` of an R = 5 L network (time beyond start-up) and
    ``femnet ensemble`` at R = L (time per network), each against a plain
    CHOLMOD (AMD) factor + 3-column solve of the same stiffness.  Each runs the
    library calls of its command (:func:`_solve_file`,
    :func:`~femnet.ensemble.runner.run_ensemble`), without argument parsing."""
    return [_fresh("_one_solve_target", 5.0, seed, repeat),
            _fresh("_one_ensemble_target", 1.0, seed, n)]


def _one_solve_target(R, seed, repeat):
    import os
    import tempfile

    from femnet.bench.reference import LOADS, REF, bare_cvxopt
    from femnet.frame.loads import make_load
    from femnet.frame.response import compile_model
    from femnet.io.npz import load_network, save_network
    from femnet.network import make_disc_network

    with tempfile.TemporaryDirectory() as tmp:
        path, out = os.path.join(tmp, "net.npz"), os.path.join(tmp, "sol.npz")
        save_network(path, make_disc_network(R=R, seed=seed, **REF))
        _solve_file(path, out)                   # start-up: imports, first calls
        ts = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            _solve_file(path, out)
            ts.append(time.perf_counter() - t0)
        net = load_network(path)
    fm = compile_model(net)
    dofs, K = fm.dofs, fm.system
    B = np.column_stack([make_load(net, dofs, spec, K).rhs for spec in LOADS])
    bare = float(np.median([bare_cvxopt(K, B) for _ in range(repeat)]))
    t = float(np.median(ts))
    return {"target": f"femnet solve, R = {R:g} L", "dofs": dofs.n_dof, "time_s": t,
            "bare_amd_s": bare, "ratio": t / bare, "limit": 1.2}


def _solve_file(path, out):
    """What ``femnet solve path -o out`` does, through the library: read the
    network, solve the point force at its origin, write the solution file with
    midpoint displacements, member forces and reactions."""
    from femnet.frame.response import solve
    from femnet.io.npz import load_network, save_solution

    net = load_network(path)
    (sol,) = solve(net, [("monopole", {"angle": 0.0, "f": 1.0})],
                   solver=("cholmod", {"ordering": "auto"}), members=True)
    save_solution(out, sol)


def _one_ensemble_target(R, seed, n):
    import os
    import tempfile

    from femnet.bench.reference import LOADS, REF, bare_cvxopt
    from femnet.ensemble.runner import make_network, make_params, run_ensemble
    from femnet.frame.loads import make_load
    from femnet.frame.response import compile_model

    params = make_params(REF["L_over_lc"], R, seed, lam=REF["lam"])
    with tempfile.TemporaryDirectory() as tmp:
        # what ``femnet ensemble --R R --seed seed --workers 1 -q`` runs
        run_ensemble(os.path.join(tmp, "warm.h5"), 5, params, workers=1, progress=False)  # start-up
        t0 = time.perf_counter()
        run_ensemble(os.path.join(tmp, "run.h5"), n, params, workers=1, progress=False)
        t = (time.perf_counter() - t0) / n
    bare = []
    for i in range(n):
        net = make_network(params, i)
        fm = compile_model(net)
        dofs, K = fm.dofs, fm.system
        B = np.column_stack([make_load(net, dofs, spec, K).rhs for spec in LOADS])
        bare.append(bare_cvxopt(K, B))
    b = float(np.mean(bare))
    return {"target": f"femnet ensemble, R = {R:g} L, per network", "networks": n,
            "time_s": t, "bare_amd_s": b, "ratio": t / b, "limit": 2.2}
