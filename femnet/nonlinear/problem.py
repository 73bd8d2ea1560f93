"""Geometrically nonlinear solve of a problem file (``femnet solve PROBLEM.json --nonlinear``).

The problem is compiled exactly as for the linear solve (:mod:`femnet.problem.linear`:
support checks, dof numbering with hinged / welded / spring crosslinks, imposed
end displacements ``d0`` for prescribed supports and periodic strain images,
nodal forces and moments), then solved with the corotational frame
(:mod:`femnet.nonlinear.corotational`) along the load factor ``lam = 1/N ..
1``: dead loads ``lam f``, prescribed displacements and strain ``lam d0``.

The result is a :class:`~femnet.frame.response.Solution` (the fields of
a linear solve: displacements, rotations, member forces in the current chord
axes, energies, reactions) plus the load path (``path_load``,
``path_energy``, ``path_iterations`` and the other ``path_*`` arrays of
:class:`~femnet.nonlinear.newton.PathResult`).  With ``arc_length=True`` the
load factor is an unknown of the path (:mod:`femnet.nonlinear.arclength`):
``path_load`` then follows it through limit points (it may decrease) and the
path ends where it first reaches 1.
"""

from dataclasses import replace

import numpy as np

from femnet.errors import FemnetError
from femnet.frame.energy import imposed_arrays
from femnet.frame.forces import nodal_sums
from femnet.frame.response import Solution
from femnet.nonlinear.corotational import Frame
from femnet.nonlinear.corotational3d import Frame3D
from femnet.nonlinear.newton import NewtonOptions
from femnet.nonlinear.solve import solve_nonlinear
from femnet.problem.linear import prepare
from femnet.solvers.base import DEFAULT_SOLVER, SolveInfo


def solve_problem_nonlinear(problem, steps=10, solver=DEFAULT_SOLVER, options=None, arc_length=False,
                            segment_elements="auto", branch="stable"):
    """``(Solution, path dict)`` of ``problem`` at load factor 1 in ``steps`` increments
    (``arc_length``: by arc-length continuation whose first step is ``1/steps`` long,
    through limit points; :mod:`femnet.nonlinear.arclength`; ``segment_elements``:
    elements per segment, :func:`~femnet.nonlinear.solve.solve_nonlinear`; ``branch``: at a
    bifurcation ``stable`` follows the stable branch, ``primary`` keeps the primary one,
    whose states beyond are unstable: ``Solution.status``).  The path dict holds the
    ``path_*`` arrays and ``segment_elements`` (m,).  3D problems are solved with
    :class:`~femnet.nonlinear.corotational3d.Frame3D` (the spins of straight fibres
    between ball joints removed as in the linear solve; moments conjugate to the
    rotation vectors) and report the 3D keys of a linear solve."""
    if len(problem.pair_nodes) or len(problem.cell_centre) or len(problem.inclusion_centre):
        raise FemnetError("force pairs, cells and inclusions are solved linearly only: their "
                          "forces follow the nodes, which the nonlinear solve does not model yet")
    model, load, balance, notes = prepare(problem)
    dofs = model.dofs
    dim, width = problem.dim, 2 * dofs.end_width
    idx, d0 = imposed_arrays(load.imposed, width)
    d0_seg = np.zeros((problem.n_segments, width))
    np.add.at(d0_seg, idx, d0)                  # supports, strain images and dipoles
    frame = (Frame if dim == 2 else Frame3D).from_model(model, d0=d0_seg, f=load.nodal)
    opts = options or NewtonOptions(solver=solver, arc_length=arc_length, branch=branch)
    out = solve_nonlinear(frame, problem.segments, dofs.trans, steps, node_d0=problem.prescribed,
                          options=opts, segment_elements=segment_elements)
    lam = float(out["path_load"][-1])
    node_f, node_m = nodal_sums(problem.segments, out["end_forces"], problem.n_nodes)
    applied_m = load.moment
    fix = np.asarray(problem.fix, bool)
    U = out["displacement"]
    if balance:
        U = U - U.mean(axis=0)
        notes.append("mean node displacement set to zero (periodic, no supports)")
    notes.append(f"geometrically nonlinear (corotational): {out['convergence']}")
    info = SolveInfo("newton+" + (opts.solver[0] if not isinstance(opts.solver, str) else opts.solver),
                     np.array([out["residual"]]), np.array([int(np.sum(out["path_iterations"]))]))
    lc = replace(load, force=lam * load.force, name="nonlinear",
                 description=dict(load.description, nonlinear=True, load_factor=lam))
    members = ("shear_force", "moment") if dim == 2 else ("torque", "end_force", "end_moment", "twist_energy")
    sol = Solution(model, lc, out["x"], info, U, **{k: out[k] for k in (
                       "stretch_energy", "bend_energy", "spring_energy", "rotation", "axial_force",
                       *members)},
                   reaction=np.where(fix[:, :dim], node_f - lam * problem.force, 0.0),
                   reaction_moment=np.where(fix[:, dim] if dim == 2 else fix[:, dim:dim + 1],
                                            node_m - lam * applied_m, 0.0),
                   notes=notes, source=problem,
                   status="ok" if out["path_negative"][-1] <= 0 else "unstable")
    return sol, {k: v for k, v in out.items() if k.startswith("path_") or k == "segment_elements"}
