"""Benchmark cases: pipeline stages, solvers, discretisation, scaling, stability."""

import time

import numpy as np

from femnet.bench.reference import LOADS, REF, bare_cvxopt
from femnet.errors import FemnetError
from femnet.frame.response import solve
from femnet.network import make_disc_network
from femnet.timing import record

STAGES = ("generate", "prune", "assemble", "factor", "solve", "energy", "accumulate")


def _field(sols):
    return np.concatenate([s.displacement.ravel() for s in sols])


def _rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def pipeline(R=1.0, n=30, seed=0, solver=("cholmod", {}), accumulate=True):
    """Median time per network and per stage, the whole per-network job.

    With ``accumulate`` the ensemble accumulation of :mod:`femnet.ensemble` is
    included.
    """
    acc = _accumulator(R) if accumulate else None
    per = []
    for i in range(n):
        with record() as t:
            t0 = time.perf_counter()
            net = make_disc_network(R=R, seed=np.random.SeedSequence(seed, spawn_key=(i,)), **REF)
            sols = solve(net, LOADS, solver=solver)
            if acc is not None:
                t1 = time.perf_counter()
                acc(net, sols)
                t["accumulate"] = time.perf_counter() - t1
            t["total"] = time.perf_counter() - t0
        per.append(t)
    rows = [{"stage": k, "median_ms": 1e3 * float(np.median([p.get(k, 0.0) for p in per]))}
            for k in STAGES + ("total",)]
    return rows


def _accumulator(R):
    """The ensemble's per-network binning (polar grid, energies), as ``femnet ensemble`` runs it."""
    from femnet.ensemble.grid import Grid, bin_response
    grid = Grid(R=R, nr=20, nt=64, nc=24)
    return lambda net, sols: bin_response(net, sols, grid)


def solvers(R=1.0, n=5, seed=0):
    """Solver choice against the error of the solution (median over ``n`` networks)."""
    from femnet.frame.factorized import factorize
    from femnet.frame.loads import make_load
    from femnet.frame.response import compile_model

    methods = [("cholmod", {}), ("cholespy", {}), ("superlu", {}),
               ("amg", {"tol": 1e-6, "maxiter": 20000}),
               ("amg", {"tol": 1e-8, "maxiter": 20000}),
               ("amg", {"tol": 1e-10, "maxiter": 20000}),
               ("amg-noB", {"tol": 1e-8, "maxiter": 20000})]
    out = {m[0] + (f" tol={m[1]['tol']:g}" if "tol" in m[1] else ""): [] for m in methods}
    out["bare cvxopt factor+solve"] = []
    for i in range(n):
        net = make_disc_network(R=R, seed=np.random.SeedSequence(seed, spawn_key=(i,)), **REF)
        fm = compile_model(net)
        dofs, K = fm.dofs, fm.system
        B = np.column_stack([make_load(net, dofs, l, K).rhs for l in LOADS])
        Xref, _ = factorize(fm, ("superlu", {"tol": 1e-12, "max_refine": 10})).solve_columns(B)
        for (name, opts), key in zip(methods, out):
            o = dict(opts, B=None) if name == "amg-noB" else dict(opts)   # amg: the rigid-body modes
            real = "amg" if name == "amg-noB" else name
            if real == "cholespy":
                try:
                    import cholespy  # noqa: F401
                except ImportError:
                    continue
            t0 = time.perf_counter()
            try:
                X, info = factorize(fm, (real, o)).solve_columns(B)
                err, its, res = _rel(X, Xref), int(np.max(info.iterations)), float(np.max(info.residual))
            except FemnetError:
                err, its, res = np.nan, -1, np.nan
            out[key].append((time.perf_counter() - t0, err, its, res))
        out["bare cvxopt factor+solve"].append((bare_cvxopt(K, B), 0.0, 0, np.nan))
    rows = []
    for key, vals in out.items():
        if not vals:
            continue
        v = np.array(vals, dtype=float)
        rows.append({"solver": key, "median_ms": 1e3 * np.median(v[:, 0]),
                     "max_rel_error": np.nanmax(v[:, 1]) if np.isfinite(v[:, 1]).any() else np.nan,
                     "iterations": int(np.median(v[:, 2])), "residual": np.nanmax(v[:, 3])
                     if np.isfinite(v[:, 3]).any() else np.nan})
    return rows


def threshold(R=1.0, n=5, seed=0, values=(0.0, 1e-4, 1e-3, 3e-3, 1e-2, 3e-2)):
    """Short-segment contraction threshold (fraction of l_c) against error and conditioning."""
    rows = {v: [] for v in values}
    for i in range(n):
        ss = np.random.SeedSequence(seed, spawn_key=(i,))
        ref = None
        for v in values:
            net = make_disc_network(R=R, seed=ss, min_segment=v, **REF)
            t0 = time.perf_counter()
            try:
                sols = solve(net, LOADS)
            except FemnetError as exc:
                rows[v].append((net.n_contracted, np.nan, np.nan, np.nan, time.perf_counter() - t0,
                                str(exc)[:40]))
                continue
            dt = time.perf_counter() - t0
            if ref is None:
                ref = (net, sols)
            err = _common_field_error(ref, (net, sols))
            rows[v].append((net.n_contracted, float(np.max(sols[0].info.residual)),
                            sols[0].info.min_eig, err, dt, ""))
    out = []
    for v, vals in rows.items():
        ok = [x for x in vals if not x[5]]
        out.append({"min_segment/l_c": v, "contracted": float(np.mean([x[0] for x in vals])),
                    "failed": len(vals) - len(ok),
                    "max_residual": max((x[1] for x in ok), default=np.nan),
                    "min_eig": min((x[2] for x in ok), default=np.nan),
                    "max_field_error": max((x[3] for x in ok), default=np.nan),
                    "median_ms": 1e3 * float(np.median([x[4] for x in vals]))})
    return out


def _common_field_error(a, b):
    """Relative difference of displacements at the nodes both networks share
    (contraction merges nodes, so compare by position)."""
    from scipy.spatial import cKDTree
    na, sa = a
    nb, sb = b
    dist, idx = cKDTree(nb.points).query(na.points)
    keep = dist < 1e-12
    ua = np.concatenate([s.displacement[keep] for s in sa])
    ub = np.concatenate([s.displacement[idx[keep]] for s in sb])
    return _rel(ub, ua)


def midpoints(R=1.0, n=5, seed=0):
    """Condensed Hermite segments against the paper's explicit midpoint nodes."""
    out = []
    for mode in (False, True):
        ts, errs, dofs = [], [], []
        for i in range(n):
            net = make_disc_network(R=R, seed=np.random.SeedSequence(seed, spawn_key=(i,)), **REF)
            t0 = time.perf_counter()
            sols = solve(net, LOADS, midpoints=mode)
            ts.append(time.perf_counter() - t0)
            ref = solve(net, LOADS)
            errs.append(_rel(_field(sols), _field(ref)))
            dofs.append(sols[0].dofs.n_dof)
        out.append({"model": "explicit midpoints" if mode else "condensed (default)",
                    "dofs": int(np.median(dofs)), "median_ms": 1e3 * float(np.median(ts)),
                    "max_rel_difference": max(errs)})
    return out


def scaling(radii=(1, 2, 3, 5, 7, 10), seed=0):
    """DOFs, time per stage and peak memory against R, each R in a fresh process."""
    import json
    import subprocess
    import sys
    rows = []
    for R in radii:
        code = ("import json,resource,time,numpy as np\n"
                "from femnet.bench.cases import _one_scaling\n"
                f"print(json.dumps(_one_scaling({R}, {seed})))")
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        if p.returncode:
            rows.append({"R": R, "error": p.stderr.strip().splitlines()[-1][:80]})
            continue
        rows.append(json.loads(p.stdout.strip().splitlines()[-1]))
    return rows


def _one_scaling(R, seed):
    import resource
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with record() as t:
        t0 = time.perf_counter()
        net = make_disc_network(R=R, seed=seed, **REF)
        sols = solve(net, LOADS)
        total = time.perf_counter() - t0
    row = {"R": R, "nodes": net.n_nodes, "segments": net.n_segments,
           "dofs": sols[0].dofs.n_dof, "total_s": total,
           "peak_rss_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
           "baseline_rss_MB": rss0 / 1024, "residual": float(np.max(sols[0].info.residual))}
    row.update({f"{k}_s": v for k, v in t.items()})
    return row


def stress(seed=0):
    """Numerical stability across stiffness, density and near-coincident crossings."""
    rows = []
    for l_b in (1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0):
        rows.append(_status(f"l_b/L={l_b:g}", dict(L_over_lc=29.1, R=1.0, l_b=l_b), seed, 5))
    for d in (6.0, 7.0, 8.0, 10.0):
        rows.append(_status(f"L/l_c={d:g} (near threshold)", dict(L_over_lc=d, R=2.0, lam=0.2),
                            seed, 20))
    rows.append(_status("no contraction (min_segment=0)",
                        dict(L_over_lc=29.1, R=1.0, lam=0.191, min_segment=0.0), seed, 10))
    rows.append(_status("R=3L no contraction", dict(L_over_lc=29.1, R=3.0, lam=0.191,
                                                    min_segment=0.0), seed, 3))
    return rows


def _status(name, kw, seed, n):
    counts = {"ok": 0}
    res, mins, shortest = [], [], []
    for i in range(n):
        try:
            net = make_disc_network(seed=np.random.SeedSequence(seed, spawn_key=(i,)), **kw)
            shortest.append(net.segment_lengths().min())
            sols = solve(net, LOADS)
        except FemnetError as exc:
            key = type(exc).__name__
            counts[key] = counts.get(key, 0) + 1
            continue
        counts["ok"] += 1
        res.append(max(np.max(s.info.residual) for s in sols))
        mins.append(sols[0].info.min_eig)
    return {"case": name, "networks": n, **{k: v for k, v in counts.items()},
            "max_residual": max(res, default=np.nan), "min_eig": min(mins, default=np.nan),
            "shortest_segment": min(shortest, default=np.nan)}


def greens(n=4, seed=0, box=4.0, R=2.0, sources=(8, 16, 32, 64), solver=None):
    """``femnet greens`` per source sample against a disc network of similar area.

    In one process, one worker, interleaved network by network (so a noisy
    machine slows both alike): the whole ``femnet ensemble`` job of a disc of
    radius ``R`` (generation, 3 load cases, binning) and the whole
    ``femnet greens`` job of a periodic box (generation, one factorization,
    3 columns per source, binning) for each number of sources.  Medians over
    ``n`` networks.  ``fixed_s`` (generation, pinning, elements, factorization)
    and ``triangular_s`` (time inside CHOLMOD's solves) give ``floor``: the
    disc / source ratio if everything else cost nothing.
    """
    from femnet.ensemble.grid import Grid
    from femnet.ensemble.runner import make_params, network_result
    from femnet.runs.runner import single_threaded_blas
    from femnet.greens.runner import greens_result, make_greens_params

    dp = make_params(REF["L_over_lc"], R, seed, lam=REF["lam"])
    dgrid = Grid(R=R)
    gps = {S: make_greens_params(REF["L_over_lc"], box, S, seed, lam=REF["lam"], solver=solver)
           for S in sources}
    ggrid = Grid(R=box / 2, nr=gps[sources[0]]["nr"])
    t_disc, t_g = [], {S: [] for S in sources}
    with single_threaded_blas():
        for i in range(n):
            t0 = time.perf_counter()
            network_result(dp, i, dgrid)
            t_disc.append(time.perf_counter() - t0)
            for S in sources:
                with record() as st:
                    t0 = time.perf_counter()
                    greens_result(gps[S], i, ggrid)
                    total = time.perf_counter() - t0
                t_g[S].append((total, st.get("generate", 0.0) + st.get("factor", 0.0),
                               st.get("triangular", 0.0)))
    disc = float(np.median(t_disc))
    rows = [{"case": f"disc R = {R:g} L", "sources": 1, "per_network_s": disc, "per_source_s": disc,
             "disc_over_source": 1.0}]
    for S in sources:
        per, fixed, tri = (float(v) for v in np.median(np.array(t_g[S]), axis=0))
        rows.append({"case": f"periodic W = {box:g} L", "sources": S, "per_network_s": per,
                     "per_source_s": per / S, "disc_over_source": disc / (per / S),
                     "fixed_s": fixed, "triangular_s": tri, "floor": disc * S / (fixed + tri)})
    return rows


def ordering(radii=(1, 2, 3, 5), seed=0):
    """AMD against nested dissection, per R (:mod:`femnet.bench.ordering`)."""
    from femnet.bench.ordering import ordering as run
    return run(radii=radii, seed=seed)


def targets(seed=0):
    """Issue 12's direct-path ratios (:mod:`femnet.bench.ordering`)."""
    from femnet.bench.ordering import targets as run
    return run(seed=seed)


CASES = {"pipeline": pipeline, "solvers": solvers, "threshold": threshold,
         "midpoints": midpoints, "scaling": scaling, "stress": stress,
         "ordering": ordering, "targets": targets, "greens": greens}


def _problem(**kw):
    from femnet.bench.problem import problem_scale
    return problem_scale(**kw)


CASES["problem"] = _problem


def _nonlinear(**kw):
    from femnet.bench.nonlinear import nonlinear as run
    return run(**kw)


CASES["nonlinear"] = _nonlinear


def _nonlinear_study(**kw):
    from femnet.bench.nonlinear import study
    return study(**kw)


CASES["nonlinear-study"] = _nonlinear_study


def _minimisers(**kw):
    from femnet.bench.minimisers import minimisers
    return minimisers(**kw)


CASES["minimisers"] = _minimisers
