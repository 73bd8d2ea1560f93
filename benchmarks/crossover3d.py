"""3D solver crossover for the automatic choice (docs/3d.md, "Automatic solver
choice"): CHOLMOD against AMG-CG for 1 and 6 right-hand sides, on welded
simple-cubic lattices and random rods.

    python benchmarks/crossover3d.py [--cases sc:16 sc:24 rods:6:0.1 ...] [--maxiter 500]
    python benchmarks/crossover3d.py --quick
    python benchmarks/crossover3d.py --stall --cases sc:12 rods:6:0.2 ...

``--stall``: AMG-CG alone (at most 150 iterations) on the xy-shear and xx
columns, with the iterations :func:`femnet.solvers.auto.predicted_iterations`
predicts at 20, 30 and 40 (the stall test of ``auto``).

Every case and solver runs in a fresh process (its peak RSS is its own).  The
right-hand sides are those of the bulk tensor (:mod:`femnet.bulk.tensor`:
the six unit Voigt strains through the periodic images, one node per cluster
pinned, the spins of straight fibres removed); "1 column" is the xy shear
alone.  The welded lattice takes the three axial strains affinely (no
right-hand side): unit point forces along x, y, z on its centre node stand
in for them.  ``sc:n``: welded simple-cubic lattice of n^3 sites, l_b = 0.05 a
(benchmarks/scaling3d.py); ``rods:L/l_c:D`` random rods
(:func:`femnet.network.rods3d.make_rod_network`, box ``--box``, D in units
of l_c, lambda/L = 0.1, seed 1).  CHOLMOD (ordering ``auto``) factors once
and solves 1 column, then 6; where its probe finds zero modes (rods with
rigid sub-clusters on one joint) the bulk tensor's regularised path
(:func:`femnet.bulk.tensor.solve_regularized`: a second factor) is timed for
the 6 columns from the start.  AMG-CG (the 6 rigid-body modes as near-null
space, at most ``--maxiter`` iterations per column) builds its hierarchy
once and solves the 6 columns one by one: ``t1`` = factor or setup + the
first column, ``t6`` = factor or setup + all six.  Both certify the relative
residual 1e-10 (CHOLMOD in the energy norm, AMG-CG in the scaled 2-norm);
``energy_err`` is AMG's energy-norm error against the CHOLMOD solution
where both ran in that process (``--check``).
"""

import argparse
import json
import resource
import subprocess
import sys
import time

QUICK = ["sc:8", "rods:6:0.4"]
CASES = ["sc:12", "sc:16", "sc:20", "sc:24", "rods:6:0.2", "rods:6:0.1", "rods:6:0.05"]


def build(case, box):
    import numpy as np
    kind, *par = case.split(":")
    if kind == "sc":
        from femnet.network import simple_cubic
        from femnet.network.lattice3d import Welded
        return Welded(simple_cubic(int(par[0]), l_b=0.05))
    from femnet.network.rods3d import make_rod_network
    density, capture = float(par[0]), float(par[1])
    l_c = 1.0 / density
    return make_rod_network(density, box, np.random.SeedSequence(1), l_b=l_c * (l_c / 0.1) ** 3,
                            capture=capture * l_c, min_segment=1e-4)


def one(case, solver, box, maxiter, check):
    import numpy as np
    from femnet.bulk.strain import imposed_displacements, strain_rhs
    from femnet.bulk.tensor import bulk_dofs, solve_regularized
    from femnet.errors import FloppyNetworkError, IllConditionedError
    from femnet.frame.assembly import element_system
    from femnet.frame.nullspace import network_rigid_body_modes
    from femnet.solvers import make_solver
    net = build(case, box)
    dofs, _ = bulk_dofs(net)
    K = element_system(net, dofs)
    B = np.asfortranarray(strain_rhs(K.Ke, K.edofs, imposed_displacements(net), dofs.n_dof))
    centre = np.argmin(np.linalg.norm(net.points - np.asarray(net.box) / 2, axis=1))
    for j in np.flatnonzero(~B.any(axis=0)):            # affine strains of the lattice: point forces
        B[dofs.trans[centre, j % 3], j] = 1.0
    row = {"case": case, "dofs": int(dofs.n_dof), "solver": solver}
    if solver == "cholmod":
        t0 = time.perf_counter()
        try:
            s = make_solver(K, ("cholmod", {}))
            t_f = time.perf_counter() - t0
            t = time.perf_counter()
            s.solve(B[:, 5])
            t_1 = time.perf_counter() - t
            t = time.perf_counter()
            _, info = s.solve(B)
            row.update(t1=t_f + t_1, t6=t_f + time.perf_counter() - t, residual=float(np.max(info.residual)),
                       status="ok", ordering=info.ordering)
        except (FloppyNetworkError, IllConditionedError):  # zero modes: the bulk's regularised path
            _, res, status = solve_regularized(K, B, ("cholmod", {}))
            row.update(t1=None, t6=time.perf_counter() - t0, residual=res, status=status)
    else:
        t0 = time.perf_counter()
        s = make_solver(K, ("amg", {"B": network_rigid_body_modes(net, dofs), "maxiter": maxiter}))
        t_f = time.perf_counter() - t0
        times, its, res, X = [], [], [], np.zeros_like(B)
        for j in (5, 0, 1, 2, 3, 4):
            t = time.perf_counter()
            try:
                X[:, j], info = s.solve(B[:, j])
                its.append(int(info.iterations[0]))
                res.append(float(info.residual[0]))
            except IllConditionedError as exc:
                row["error"], row["t_failed"] = str(exc), t_f + time.perf_counter() - t
                break
            times.append(time.perf_counter() - t)
        row.update(factor=t_f, t1=t_f + times[0] if times else None,
                   t6=t_f + sum(times) if len(times) == 6 else None,
                   iterations=its, residual=max(res) if res else None)
        if check and len(times) == 6:
            Xd, _, _ = solve_regularized(K, B, ("cholmod", {}))
            E = X - Xd
            row["energy_err"] = float(np.max(np.sqrt(np.einsum("ij,ij->j", E, K @ E)
                                                     / np.einsum("ij,ij->j", B, Xd))))
    row["peak_rss_GB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    return row


def stall(case, box):
    """AMG-CG's count and its stall predictions on the xy-shear and xx columns of ``case``."""
    import numpy as np
    from femnet.bulk.strain import imposed_displacements, strain_rhs
    from femnet.bulk.tensor import bulk_dofs
    from femnet.frame.assembly import element_system
    from femnet.frame.nullspace import network_rigid_body_modes
    from femnet.solvers.amg import AMGSolver
    from femnet.solvers.auto import predicted_iterations
    net = build(case, box)
    dofs, _ = bulk_dofs(net)
    K = element_system(net, dofs)
    B = strain_rhs(K.Ke, K.edofs, imposed_displacements(net), dofs.n_dof)
    centre = np.argmin(np.linalg.norm(net.points - np.asarray(net.box) / 2, axis=1))
    if not B[:, 0].any():                               # the lattice's affine xx: a point force
        B[dofs.trans[centre, 0], 0] = 1.0
    s = AMGSolver(K, B=network_rigid_body_modes(net, dofs), maxiter=150)
    row = {"case": case, "dofs": int(dofs.n_dof)}
    for j, name in ((5, "xy"), (0, "xx")):
        h = []
        s.ml.solve(B[:, j] * s.d, tol=1e-10, maxiter=150, accel="cg", residuals=h)
        row[name] = {"iterations": len(h) - 1, "residual": h[-1] / h[0],
                     "predicted": {k: round(float(predicted_iterations(h[:k + 1], 1e-10)), 1)
                                   for k in (20, 30, 40) if k < len(h)}}
    return row


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", nargs="+", default=CASES)
    p.add_argument("--solvers", nargs="+", default=["cholmod", "amg"], choices=["cholmod", "amg"])
    p.add_argument("--box", type=float, default=2.2, help="rod box side (units of L)")
    p.add_argument("--maxiter", type=int, default=500, help="AMG-CG iterations per column")
    p.add_argument("--check", action="store_true", help="AMG's energy-norm error against CHOLMOD")
    p.add_argument("--quick", action="store_true", help="two small cases")
    p.add_argument("--stall", action="store_true", help="AMG-CG's stall predictions (auto's test)")
    p.add_argument("--one", nargs=2, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.one:
        print(json.dumps(one(a.one[0], a.one[1], a.box, a.maxiter, a.check)))
        return
    if a.stall:
        for case in (QUICK if a.quick else a.cases):
            print(json.dumps(stall(case, a.box)), flush=True)
        return
    for case in (QUICK if a.quick else a.cases):
        for solver in a.solvers:
            cmd = [sys.executable, __file__, "--one", case, solver, "--box", str(a.box),
                   "--maxiter", str(a.maxiter)] + (["--check"] if a.check else [])
            r = subprocess.run(cmd, capture_output=True, text=True)
            print(r.stdout.strip() if r.returncode == 0 else
                  json.dumps({"case": case, "solver": solver,
                              "error": (r.stderr.strip().splitlines() or ["?"])[-1]}), flush=True)


if __name__ == "__main__":
    main()
