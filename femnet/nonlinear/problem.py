"""Geometrically nonlinear solve of a problem file (``femnet solve PROBLEM.json --nonlinear``).

The problem is compiled exactly as for the linear solve (:mod:`femnet.problem.linear`:
support checks, dof numbering with hinged / welded / spring crosslinks, imposed
end displacements ``d0`` for prescribed supports and periodic strain images,
nodal forces and moments), then solved with the corotational frame
(:mod:`femnet.nonlinear.corotational`) along the load factor ``lam = 1/N ..
1``: dead loads ``lam f``, prescribed displacements and strain ``lam d0``.

The result is a :class:`~femnet.problem.linear.ProblemSolution` (same keys as
a linear solve: displacements, rotations, member forces in the current chord
axes, energies, reactions) plus the load path (``path_load``,
``path_energy``, ``path_iterations`` and the other ``path_*`` arrays of
:class:`~femnet.nonlinear.newton.PathResult`).  With ``arc_length=True`` the
load factor is an unknown of the path (:mod:`femnet.nonlinear.arclength`):
``path_load`` then follows it through limit points (it may decrease) and the
path ends where it first reaches 1.
"""

import numpy as np

from femnet.frame.forces import nodal_sums
from femnet.nonlinear.corotational import Frame
from femnet.nonlinear.newton import NewtonOptions
from femnet.nonlinear.solve import solve_nonlinear
from femnet.problem.linear import (DEFAULT_SOLVER, ProblemSolution, imposed_end_displacements,
                                   prepare)
from femnet.solvers.base import SolveInfo


def solve_problem_nonlinear(problem, steps=10, solver=DEFAULT_SOLVER, options=None, arc_length=False,
                            segment_elements="auto"):
    """``(ProblemSolution, path dict)`` of ``problem`` at load factor 1 in ``steps`` increments
    (``arc_length``: by arc-length continuation whose first step is ``1/steps`` long,
    through limit points; :mod:`femnet.nonlinear.arclength`; ``segment_elements``:
    elements per segment, :func:`~femnet.nonlinear.solve.solve_nonlinear`).  The path
    dict holds the ``path_*`` arrays and ``segment_elements`` (m,)."""
    work, dofs, force, f, balance, notes = prepare(problem)
    frame = Frame.from_network(work, dofs, d0=imposed_end_displacements(problem), f=f)
    opts = options or NewtonOptions(solver=solver, arc_length=arc_length)
    out = solve_nonlinear(frame, problem.segments, dofs.trans, steps, node_d0=problem.prescribed,
                          options=opts, segment_elements=segment_elements)
    lam = float(out["path_load"][-1])
    n = problem.n_nodes
    node_f, node_m = nodal_sums(problem.segments, out["end_forces"], n)
    applied_m = (np.bincount(problem.moment_node, problem.moment_value, minlength=n)
                 if len(problem.moment_node) else np.zeros(n))
    fix = np.asarray(problem.fix, bool)
    U = out["displacement"]
    if balance:
        U = U - U.mean(axis=0)
        notes.append("mean node displacement set to zero (periodic, no supports)")
    notes.append(f"geometrically nonlinear (corotational): {out['convergence']}")
    info = SolveInfo("newton+" + (opts.solver[0] if not isinstance(opts.solver, str) else opts.solver),
                     np.array([out["residual"]]), np.array([int(np.sum(out["path_iterations"]))]))
    sol = ProblemSolution(problem, U, out["rotation"], out["axial_force"], out["shear_force"],
                          out["moment"], out["stretch_energy"], out["bend_energy"], out["spring_energy"],
                          np.where(fix[:, :2], node_f - lam * problem.force, 0.0),
                          np.where(fix[:, 2], node_m - lam * applied_m, 0.0), lam * force, info, notes)
    return sol, {k: v for k, v in out.items() if k.startswith("path_") or k == "segment_elements"}
