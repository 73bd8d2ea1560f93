"""3D scaling: CHOLMOD (AMD and nested dissection) against AMG-CG, in dofs and memory.

Each case runs in a fresh process (its peak RSS is the case's own): a periodic
3D network (a welded simple-cubic lattice of n^3 sites, or random rods at
L/l_c, lambda/L = 0.191), one node held against the translation null modes,
the free spins of straight fibres removed (:func:`femnet.frame.nullspace.remove_spins`),
a unit point force on a node in the middle; solved to the certified energy-norm
residual 1e-10 by

* ``cholmod`` with ``ordering="amd"`` and ``ordering="nd"`` (METIS on the node graph),
* ``amg`` (pyamg smoothed aggregation + CG) with the 6 rigid-body modes per node as
  near-null space.

Prints one row per case and solver: dofs, seconds (assemble excluded), peak RSS.
``python benchmarks/scaling3d.py [--max-dofs N] [--json]``.
"""

import argparse
import json
import resource
import subprocess
import sys
import time

CASES = ([("sc", n) for n in (8, 12, 16, 24, 32, 40)] +
         [("fcc", n) for n in (4, 6, 8, 12)])
SOLVERS = (("cholmod", {"ordering": "amd"}), ("cholmod", {"ordering": "nd"}), ("amg", {}))


def build(kind, size):
    import numpy as np
    from femnet.network import fcc, simple_cubic
    from femnet.network.lattice3d import Welded
    from femnet.frame.graph import component_labels, representatives
    net = (simple_cubic if kind == "sc" else fcc)(int(size), l_b=0.05)
    # hold one node of every cluster (clusters interpenetrate in 3D) against translation
    lab = component_labels(net.n_nodes, *net.segments.T)
    net.boundary = np.zeros(net.n_nodes, bool)
    net.boundary[representatives(lab)] = True
    return Welded(net) if kind == "sc" else net


def one(kind, size, solver, opts):
    import numpy as np
    from femnet.frame.assembly import element_system
    from femnet.frame.dofs import make_dofs
    from femnet.frame.nullspace import network_rigid_body_modes, remove_spins
    from femnet.solvers import make_solver
    net = build(kind, size)
    dofs, spins = remove_spins(net, make_dofs(net))
    K = element_system(net, dofs)
    f = np.zeros(dofs.n_dof)
    centre = np.argmin(np.linalg.norm(net.points - np.asarray(net.box) / 2, axis=1))
    f[dofs.trans[centre, 0]] = 1.0
    if solver == "amg":
        opts = dict(opts, B=network_rigid_body_modes(net, dofs))
    t0 = time.perf_counter()
    x, info = make_solver(K, (solver, opts)).solve(f)
    t = time.perf_counter() - t0
    return {"case": f"{kind} {size:g}", "dofs": int(dofs.n_dof), "spins": int(len(spins)),
            "solver": solver + (f":{opts['ordering']}" if "ordering" in opts else ""),
            "seconds": t, "residual": float(np.max(info.residual)),
            "iterations": int(np.max(info.iterations)),
            "peak_rss_GB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--max-dofs", type=float, default=1.5e6)
    p.add_argument("--json", action="store_true")
    p.add_argument("--one", nargs=4, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.one:
        kind, size, solver, opts = a.one
        print(json.dumps(one(kind, float(size), solver, json.loads(opts))))
        return
    rows = []
    for kind, size in CASES:
        for solver, opts in SOLVERS:
            r = subprocess.run([sys.executable, __file__, "--one", kind, str(size), solver,
                                json.dumps(opts)], capture_output=True, text=True)
            if r.returncode:
                rows.append({"case": f"{kind} {size:g}", "solver": solver, "error": r.stderr.strip().splitlines()[-1]})
            else:
                rows.append(json.loads(r.stdout))
            print(json.dumps(rows[-1]) if a.json else
                  "  ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                            for k, v in rows[-1].items()), flush=True)
        if rows[-1].get("dofs", 0) > a.max_dofs:
            break


if __name__ == "__main__":
    main()
