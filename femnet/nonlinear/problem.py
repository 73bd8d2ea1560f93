"""Geometrically nonlinear solve of a problem file (``femnet solve PROBLEM.json --nonlinear``).

The problem is compiled exactly as for the linear solve (:mod:`femnet.problem.linear`:
support checks, dof numbering with hinged / welded / spring crosslinks, imposed
end displacements ``d0`` for prescribed supports and periodic strain images,
nodal forces and moments), then solved with the corotational frame
(:mod:`femnet.nonlinear.corotational`) along the load factor ``lam = 1/N ..
1``: dead loads ``lam f``, prescribed displacements and strain ``lam d0``.

Active loads (:mod:`femnet.problem.active`) follow the nodes: force pairs (and
the pairs of cells) act along the current line between their nodes, and an
inclusion pulling by force pulls its nodes towards its centre carried with
the mean translation of its nodes, less the mean pull
(:class:`~femnet.nonlinear.corotational.FollowerForces`: a potential, so the
tangent stays symmetric; at the reference state exactly the linear solve's
load), all times ``lam``.  An inclusion that imposes a contraction is a set of
supports moved by ``lam`` times their displacement
(:func:`~femnet.problem.active.with_inclusion_supports`): the reported
displacements there are those, and their reactions the forces the inclusion
exerts.  Reactions are the nodes' element forces less the dead loads and the
follower forces in the final configuration.

The result is a :class:`~femnet.frame.solution.Solution` (the fields of
a linear solve: displacements, rotations, member forces in the current chord
axes, energies, reactions; ``applied_force`` the dead loads and follower
forces at the final state) plus the load path (``path_load``,
``path_energy``, ``path_iterations`` and the other ``path_*`` arrays of
:class:`~femnet.nonlinear.newton.PathResult`), ``segment_elements``,
``end_forces`` (m, 6) (the forces and moments the segments' ends exert on
their nodes, global axes) and ``bow`` (m,) (:func:`segment_bows`).  With
``arc_length=True`` the load factor is an unknown of the path
(:mod:`femnet.nonlinear.arclength`): ``path_load`` then follows it through
limit points (it may decrease) and the path ends where it first reaches 1.

:func:`solve_problem_path` follows one problem through several load factors
(continuation, the error estimate and stability tracking of
:func:`~femnet.nonlinear.solve.solve_nonlinear`) and hands the state at each to
a callback (:class:`NonlinearState`): the force levels of ``femnet active``.
"""

from dataclasses import dataclass, replace

import numpy as np

from femnet.errors import FemnetError
from femnet.frame.energy import imposed_arrays
from femnet.frame.forces import nodal_sums
from femnet.frame.solution import Solution
from femnet.nonlinear.corotational import FollowerForces, Frame
from femnet.nonlinear.corotational3d import Frame3D
from femnet.nonlinear.estimate import ERROR_TOL
from femnet.nonlinear.newton import NewtonOptions, residual_norms
from femnet.nonlinear.path import solve_path
from femnet.nonlinear.refine import Refiner, spans
from femnet.nonlinear.segments import AUTO_FORCE, segment_counts, subdivide
from femnet.nonlinear.solve import solve_nonlinear
from femnet.problem.active import active_forces, image
from femnet.problem.linear import prepare, with_active_supports
from femnet.solvers.base import DEFAULT_SOLVER, SolveInfo


def _without_active(problem):
    """``problem`` without its pairs, cells and inclusions (its dead loads alone)."""
    dim = problem.dim
    return replace(problem, pair_nodes=np.zeros((0, 2), np.int64), pair_force=np.zeros(0),
                   cell_centre=np.zeros((0, 2)), cell_radius=np.zeros(0), cell_angle=np.zeros(0),
                   cell_force=np.zeros(0), cell_pairs=np.zeros(0, np.int64),
                   inclusion_centre=np.zeros((0, dim)), inclusion_radius=np.zeros(0),
                   inclusion_value=np.zeros(0), inclusion_imposed=np.zeros(0, bool))


def follower_forces(problem, dofs):
    """``(FollowerForces or None, ActiveForces)`` of the pairs, cells and inclusions pulling
    by force of ``problem`` (its imposed inclusions already supports,
    :func:`~femnet.problem.linear.with_active_supports`) on the dofs ``dofs``: the
    reference vectors as minimum images, the supported nodes' prescribed
    translations and, under a periodic strain, the strain shift of a node reached
    through an image as their ``d0``."""
    act = active_forces(problem)
    if not len(act):
        return None, act
    X = problem.points
    pres = np.where(np.asarray(problem.fix, bool)[:, :2], problem.prescribed, 0.0)
    strain = np.asarray(problem.strain, float) if problem.strain is not None and problem.box is not None \
        else None
    i, j = act.pair_nodes.T
    v0 = act.pair_vectors(X)
    d0 = np.hstack([pres[i], pres[j]])
    nodes, g = act.radial_nodes, act.radial_group
    r0 = image(problem, X[nodes] - act.radial_centre[g])
    rd0 = pres[nodes]
    if strain is not None:
        d0[:, 2:] += (v0 - (X[j] - X[i])) @ strain.T
        rd0 = rd0 + (r0 - (X[nodes] - act.radial_centre[g])) @ strain.T
    trans = dofs.trans
    return FollowerForces(np.hstack([trans[i], trans[j]]), v0, act.pair_force, d0, trans[nodes], r0, g,
                          act.radial_force, rd0), act


@dataclass
class _Setup:
    """What every nonlinear solve of one problem shares."""

    problem: object          #: the problem as given
    supported: object        #: with its imposed inclusions as supports
    model: object
    load: object             #: the dead loads' LoadCase (no active forces)
    balance: bool
    notes: list
    frame: Frame
    active: object           #: the problem's ActiveForces (reference definitions)


def _setup(problem):
    ps = with_active_supports(problem)
    if problem.dim == 3 and len(active_forces(ps)):
        raise FemnetError("force pairs, cells and inclusions pulling by force are solved "
                          "nonlinearly in 2D only (their 3D follower forces are not built)")
    model, load, balance, notes = prepare(_without_active(ps))
    dofs = model.dofs
    follow, act = follower_forces(ps, dofs)
    width = 2 * dofs.end_width
    idx, d0 = imposed_arrays(load.imposed, width)
    d0_seg = np.zeros((problem.n_segments, width))
    np.add.at(d0_seg, idx, d0)                  # supports, strain images and dipoles
    frame = Frame.from_model(model, d0=d0_seg, f=load.nodal, follow=follow) if problem.dim == 2 else \
        Frame3D.from_model(model, d0=d0_seg, f=load.nodal)
    desc = dict(load.description)
    for key, count in (("pairs", len(problem.pair_force)), ("cells", len(problem.cell_force)),
                       ("inclusions", len(problem.inclusion_radius))):
        if count:
            desc[key] = count
    load = replace(load, description=desc, active=act if len(act) else None)
    return _Setup(problem, ps, model, load, balance, notes, frame, act)


@dataclass
class NonlinearState:
    """One converged state of a problem's nonlinear path (``m`` segments).

    ``solution`` the :class:`~femnet.frame.solution.Solution` there (``applied_force``
    the dead loads and follower forces at the state, ``reaction`` the supports'
    forces); ``end_forces`` (m, 6) forces and moments the segments' ends exert on
    their nodes (global axes); ``chords`` (m, 2) current segment chords (periodic
    images included); ``bow`` (m,) :func:`segment_bows`; ``error`` the error estimate
    there (NaN: not estimated); ``x`` the dofs of the refined frame, ``sub`` its
    :class:`~femnet.nonlinear.segments.Subdivision` (``sub.counts`` the elements per
    segment).
    """

    solution: Solution
    end_forces: np.ndarray
    chords: np.ndarray
    bow: np.ndarray
    error: float
    x: np.ndarray
    sub: object

    @property
    def lam(self):
        return float(self.solution.load.description["load_factor"])


def segment_bows(sub, st):
    """(m,) the largest distance of a segment's deformed shape from its current chord
    line, over its chord length: sampled at its elements' nodes and their cubics'
    midpoints (``|t_a - t_b| l / 8`` off the element chord) of the
    :class:`~femnet.nonlinear.segments.Subdivision` ``sub`` at the state ``st``."""
    m = len(sub.counts)
    v = st.v
    chord = np.zeros((m, 2))
    np.add.at(chord, sub.parent, v)
    # element a-end positions relative to their segment's a end, along the current shape
    rel = np.cumsum(v, axis=0) - v
    rel = rel - rel[sub.first][sub.parent]
    n = np.column_stack([-st.s, st.c])
    mid = rel + 0.5 * v + (st.l * (st.ta - st.tb) / 8.0)[:, None] * n
    length = np.hypot(chord[:, 0], chord[:, 1])
    t = chord / np.maximum(length, 1e-300)[:, None]
    tp = t[sub.parent]
    off = np.maximum(np.abs(tp[:, 0] * rel[:, 1] - tp[:, 1] * rel[:, 0]),
                     np.abs(tp[:, 0] * mid[:, 1] - tp[:, 1] * mid[:, 0]))
    out = np.zeros(m)
    np.maximum.at(out, sub.parent, off)
    return out / np.maximum(length, 1e-300)


def _state(setup, sub, x, lam, st, info, notes=(), status="ok", error=np.nan):
    """The :class:`NonlinearState` of ``setup``'s problem at ``(x, lam)`` of ``sub``
    (``info`` the solver's :class:`~femnet.solvers.base.SolveInfo`; ``notes`` and
    ``status`` those of the Solution)."""
    ps, frame = setup.supported, sub.frame
    trans = setup.model.dofs.trans
    n = ps.n_nodes
    disp = np.zeros((n, 2))
    free = trans >= 0
    disp[free] = x[trans[free]]                 # (every node may be fixed: x empty)
    disp = np.where(free, disp, lam * np.asarray(ps.prescribed, float).reshape(n, 2))
    if setup.balance:
        disp = disp - disp.mean(axis=0)
    end_forces = sub.segment_end_forces(frame.element_forces(st))
    node_f, node_m = nodal_sums(ps.segments, end_forces, n)
    applied = lam * setup.load.force
    if st.follow is not None:
        fol, act = frame.follow, setup.active
        gp, gr = fol.gradients(st.follow)
        f = np.zeros((n, 2))
        np.add.at(f, act.pair_nodes[:, 0], -lam * gp[:, :2])
        np.add.at(f, act.pair_nodes[:, 1], -lam * gp[:, 2:])
        np.add.at(f, act.radial_nodes, -lam * gr)
        applied = applied + f
    fix = np.asarray(ps.fix, bool)
    chords = np.zeros((ps.n_segments, 2))
    np.add.at(chords, sub.parent, st.v)
    stretch, bend, springs = frame.energies(st, x)
    lc = replace(setup.load, force=applied, name="nonlinear",
                 description=dict(setup.load.description, nonlinear=True, load_factor=float(lam)))
    sol = Solution(setup.model, lc, x[:sub.n_dof0], info, disp, stretch_energy=sub.segment_sum(stretch),
                   bend_energy=sub.segment_sum(bend), spring_energy=springs,
                   rotation=np.column_stack([st.d[sub.first, 2], st.d[sub.last, 5]]),
                   axial_force=sub.segment_mean(st.N), shear_force=sub.segment_mean(st.shear),
                   moment=np.column_stack([st.Ma[sub.first], st.Mb[sub.last]]),
                   reaction=np.where(fix[:, :2], node_f - applied, 0.0),
                   reaction_moment=np.where(fix[:, 2], node_m - lam * setup.load.moment, 0.0),
                   notes=list(notes), source=setup.problem, status=status)
    return NonlinearState(sol, end_forces, chords, segment_bows(sub, st), float(error), x, sub)


def solve_problem_nonlinear(problem, steps=10, solver=DEFAULT_SOLVER, options=None, arc_length=False,
                            segment_elements="auto", branch="stable"):
    """``(Solution, path dict)`` of ``problem`` at load factor 1 in ``steps`` increments
    (``arc_length``: by arc-length continuation whose first step is ``1/steps`` long,
    through limit points; :mod:`femnet.nonlinear.arclength`; ``segment_elements``:
    elements per segment, :func:`~femnet.nonlinear.solve.solve_nonlinear`; ``branch``: at a
    bifurcation ``stable`` follows the stable branch, ``primary`` keeps the primary one,
    whose states beyond are unstable: ``Solution.status``).  The path dict holds the
    ``path_*`` arrays, ``segment_elements`` (m,), ``end_forces`` (m, 2 w) and, in 2D,
    ``bow`` (m,) (module text).  3D problems are solved with
    :class:`~femnet.nonlinear.corotational3d.Frame3D` (the spins of straight fibres
    between ball joints removed as in the linear solve; moments conjugate to the
    rotation vectors) and report the 3D keys of a linear solve."""
    setup = _setup(problem)
    frame, ps = setup.frame, setup.supported
    opts = options or NewtonOptions(solver=solver, arc_length=arc_length, branch=branch)
    out = solve_nonlinear(frame, problem.segments, setup.model.dofs.trans, steps, node_d0=ps.prescribed,
                          options=opts, segment_elements=segment_elements)
    if problem.dim == 3:
        return _solution3d(setup, opts, out), {k: v for k, v in out.items()
                                              if k.startswith("path_") or k in ("segment_elements", "end_forces")}
    lam = float(out["path_load"][-1])
    sub = subdivide(frame, out["segment_elements"])
    x = np.concatenate([out["x"], out["x_interior"]])
    notes = setup.notes + (["mean node displacement set to zero (periodic, no supports)"] if setup.balance
                           else []) + [f"geometrically nonlinear (corotational): {out['convergence']}"]
    now = _state(setup, sub, x, lam, sub.frame.state(x, lam), _info(opts, out), notes,
                 "ok" if out["path_negative"][-1] <= 0 else "unstable")
    path = {k: v for k, v in out.items() if k.startswith("path_") or k in ("segment_elements", "end_forces")}
    path["bow"] = now.bow
    return now.solution, path


def _info(opts, out):
    """The :class:`~femnet.solvers.base.SolveInfo` of a nonlinear solve."""
    return SolveInfo("newton+" + (opts.solver[0] if not isinstance(opts.solver, str) else opts.solver),
                     np.array([out["residual"]]), np.array([int(np.sum(out["path_iterations"]))]))


def _solution3d(setup, opts, out):
    """The 3D problem's :class:`~femnet.frame.solution.Solution` of a nonlinear solve
    ``out`` (:func:`~femnet.nonlinear.solve.solve_nonlinear`), at its last load factor."""
    ps, load, dim = setup.supported, setup.load, 3
    lam = float(out["path_load"][-1])
    node_f, node_m = nodal_sums(ps.segments, out["end_forces"], ps.n_nodes)
    fix = np.asarray(ps.fix, bool)
    U = out["displacement"]
    notes = list(setup.notes)
    if setup.balance:
        U = U - U.mean(axis=0)
        notes.append("mean node displacement set to zero (periodic, no supports)")
    notes.append(f"geometrically nonlinear (corotational): {out['convergence']}")
    lc = replace(load, force=lam * load.force, name="nonlinear",
                 description=dict(load.description, nonlinear=True, load_factor=lam))
    return Solution(setup.model, lc, out["x"], _info(opts, out), U, **{k: out[k] for k in (
                        "stretch_energy", "bend_energy", "spring_energy", "rotation", "axial_force",
                        "torque", "end_force", "end_moment", "twist_energy")},
                    reaction=np.where(fix[:, :dim], node_f - lam * load.force, 0.0),
                    reaction_moment=np.where(fix[:, dim:], node_m - lam * load.moment, 0.0),
                    notes=notes, source=setup.problem,
                    status="ok" if out["path_negative"][-1] <= 0 else "unstable")


def solve_problem_path(problem, loads, record, options=None, segment_elements="auto",
                       error_tol=ERROR_TOL, skip=True, refine_critical=True):
    """Follow ``problem`` through the increasing load factors ``loads`` (load control,
    continuation from one to the next) and call ``record(k, NonlinearState)`` at each.

    ``options``: :class:`~femnet.nonlinear.newton.NewtonOptions` (default: stability
    tracked, the stable branch followed at bifurcations; ``on_indefinite="shift"``:
    quasi-static minimisation, every point a minimum).  ``segment_elements="auto"``:
    segments refined along the path until the error estimate is within
    ``error_tol`` (:class:`~femnet.nonlinear.refine.Refiner`, ``skip``: not estimated
    where the last estimate was far below the tolerance close by), and, with
    ``refine_critical`` and the stability tracked, where a critical mode needs it; an
    integer: that many elements on every segment, fixed.  Raises what
    :func:`~femnet.nonlinear.path.solve_path` raises where the path cannot be followed
    (the states before were recorded).  Returns the
    :class:`~femnet.nonlinear.newton.PathResult` (its ``path_negative``: the
    stability of every point).  2D only."""
    if problem.dim != 2:
        raise FemnetError("a problem's path through load levels (NonlinearState) is 2D only")
    setup = _setup(problem)
    frame, trans = setup.frame, setup.model.dofs.trans
    auto = isinstance(segment_elements, str) and segment_elements == "auto"
    counts = segment_counts(frame, segment_elements)
    ref = Refiner(frame, spans(frame, problem.segments, trans), counts, error_tol if auto else 0.0,
                  float(np.max(loads)), compression=AUTO_FORCE if auto else 0.0, skip=skip)
    opts = options or NewtonOptions()
    solver = opts.solver

    def callback(k, x, lam, st, tangent):
        frame = ref.sub.frame
        rel, _ = residual_norms(frame, frame.residual(x, lam, st)[0], st, lam, x)
        info = SolveInfo("newton+" + (solver[0] if not isinstance(solver, str) else solver),
                         np.array([rel]), np.array([0]))
        record(k, _state(setup, ref.sub, x, lam, st, info, setup.notes, error=ref.estimates.get(k, np.nan)))
    return solve_path(ref.sub.frame, loads, opts, callback=callback, adapt=ref.adapt if auto else None,
                      resolve=ref.resolve if auto and refine_critical and opts.on_indefinite == "track" else None)
