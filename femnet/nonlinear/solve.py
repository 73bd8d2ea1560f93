"""Final state of a nonlinear frame solve, with the keys of a linear solve.

:func:`solve_nonlinear` takes a :class:`~femnet.nonlinear.corotational.Frame`
(element arrays, however they were built: problem files, Mikado discs,
periodic boxes) plus the node maps needed to report per-node quantities,
splits its segments into elements (``segment_elements``,
:mod:`femnet.nonlinear.segments`), follows the load path in ``steps`` equal
load-factor increments to 1 and returns a dict, every per-element array
reported per original segment (``m`` segments, ``n`` nodes):

``displacement`` (n, 2)   node translations (fixed nodes: ``node_d0``, default 0)
``rotation`` (m, 2)       segment end rotations ``theta_a, theta_b``
``axial_force`` (m,)      ``N = mu e_f / l0`` (tension > 0), mean over the segment's elements
``shear_force`` (m,)      ``V = -(M_a + M_b) / l`` (along the current chord normal), mean likewise
``moment`` (m, 2)         end moments ``M_a, M_b`` on the segment (counter-clockwise > 0)
``end_forces`` (m, 6)     forces and moments the segment's ends exert on its nodes (global axes)
``stretch_energy``, ``bend_energy`` (m,)   summed over the segment's elements
``reaction`` (n, 2)       support forces at fixed translations (0 at free ones; with the dead loads they sum to zero)
``segment_elements`` (m,) elements per segment used
``path_load``, ``path_energy``, ``path_iterations`` (steps,) and the other
``path_*`` arrays of :class:`~femnet.nonlinear.newton.PathResult`, plus
``spring_energy`` (s,), ``residual`` (final relative residual force),
``convergence`` (text: the criteria met, and how the segments were split),
``x`` (n_dof,) the dofs of the original nodes, ``x_interior`` the interior
fibre nodes' dofs (:mod:`femnet.nonlinear.segments` numbering).

``segment_elements="auto"`` (the default) refines along the path
(:class:`~femnet.nonlinear.refine.Refiner`): compressed spans and segments get
elements enough to buckle where they should, and segments get twice their
elements until the error estimate (:mod:`femnet.nonlinear.estimate`: every
segment once refined) is within ``error_tol`` at every point, the state carried
over and re-converged at the same load; located critical points are re-located
on the segments their mode bends, refined until the load factor stays put
(:mod:`femnet.nonlinear.tracking`).  With ``arc_length`` (whose model stays fixed
along a path) the path is traced again on the refined segments until every point
passes.  ``path_error`` (steps,) is the estimate at every point (NaN with a fixed
count).  The stability of every point is tracked (``options.on_indefinite =
"track"``, the default: ``path_negative``, the events in ``convergence``).
"""

import numpy as np

from femnet.errors import FemnetError
from femnet.frame.forces import nodal_sums
from femnet.nonlinear.corotational3d import frame_dim, translation_mask
from femnet.nonlinear.estimate import ERROR_TOL, estimate
from femnet.nonlinear.newton import NewtonOptions
from femnet.nonlinear.path import solve_path
from femnet.nonlinear.refine import SPAN_ELEMENTS, Refiner, spans
from femnet.nonlinear.segments import AUTO_FORCE, segment_counts, subdivide


def solve_nonlinear(frame, elem_nodes, trans, steps=10, node_d0=None, options=None,
                    segment_elements="auto", error_tol=ERROR_TOL):
    """Solve ``frame`` to load factor 1 in ``steps`` increments.

    Parameters
    ----------
    frame : Frame (one element per segment)
    elem_nodes : (e, 2) node index of each element end
    trans : (n, dim) translation dofs of each node (-1: fixed)
    steps : int, number of equal load-factor increments (substeps are added as needed)
    node_d0 : (n, dim) prescribed translations of fixed nodes at load factor 1
    options : NewtonOptions (default: stability tracked, the stable branch followed at
        bifurcations, limit points raise FloppyNetworkError; ``arc_length=True``:
        continuation through them, the first step ``1/steps`` of the load, ``path_*``
        one entry per arc-length step)
    segment_elements : int or ``"auto"``, elements per segment (module text)
    error_tol : the relative tolerance of ``auto``'s error estimate
    """
    if int(steps) < 1:
        raise FemnetError(f"steps must be >= 1 (got {steps})")
    if not (np.isfinite(error_tol) and error_tol > 0):
        raise FemnetError(f"error_tol must be a positive number (got {error_tol!r})")
    elem_nodes = np.asarray(elem_nodes, dtype=np.int64)
    trans = np.asarray(trans, dtype=np.int64)
    n = len(trans)
    if elem_nodes.shape != (len(frame.vectors), 2) or trans.shape != (n, frame_dim(frame)) \
            or elem_nodes.min(initial=0) < 0 or elem_nodes.max(initial=0) >= n:
        raise FemnetError("element node map and translation dofs do not match the frame")
    opts = options or NewtonOptions()
    loads = np.arange(1, int(steps) + 1) / int(steps)
    auto = isinstance(segment_elements, str) and segment_elements == "auto"
    counts = segment_counts(frame, segment_elements)
    if not auto:
        sub = subdivide(frame, counts)
        # the compression each segment needs elements for, along the path
        ref = Refiner(frame, spans(frame, elem_nodes, trans), counts, error_tol, loads[-1])
        want = counts.copy()

        def compressed(k, x, lam, st, _):
            want[:] = np.maximum(want, ref.compressed_counts(st))
        def few():
            return (f"{int(np.sum(want > counts))} segments were compressed to {AUTO_FORCE:g} of the Euler "
                    f"load of their span (or their own) with fewer than {SPAN_ELEMENTS} elements, which "
                    f"cannot resolve their buckling: the element count limits the answer "
                    f"(segment_elements='auto' refines)")
        try:
            res = solve_path(sub.frame, loads, opts, callback=compressed)
        except FemnetError as exc:
            if not np.any(want > counts):
                raise
            err = type(exc)(f"{exc}; {few()}")
            err.__dict__.update(exc.__dict__)
            raise err from None
        out = _segment_results(sub, res, elem_nodes, trans, node_d0, None)
        if np.any(want > counts):
            out["convergence"] += f"; WARNING: {few()}"
        # the estimate of the last point says whether the fixed count limits the answer
        est = estimate(frame, sub, res.x, res.lam, res.state)
        out["path_error"] = np.append(np.full(len(res.path["path_load"]) - 1, np.nan), est.value)
        if est.value > error_tol:
            out["convergence"] += (f"; WARNING: with {segment_elements} element(s) per segment the "
                                   f"{est.describe()} exceeds {error_tol:.1e}: the element count limits "
                                   f"the accuracy (segment_elements='auto' refines)")
        return out
    span = spans(frame, elem_nodes, trans)
    if not opts.arc_length:
        ref = Refiner(frame, span, counts, error_tol, loads[-1])
        res = solve_path(ref.sub.frame, loads, opts, adapt=ref.adapt,
                         resolve=ref.resolve if opts.on_indefinite == "track" else None)
        errors = np.array([ref.estimates[k] for k in range(len(loads))])
        return _finish(ref, res, elem_nodes, trans, node_d0, errors)
    # arc length keeps its model along a path: trace it, refine where any point asks, again
    ref = Refiner(frame, span, counts, error_tol, loads[-1])
    while True:
        want, errors = _arc_pass(ref, loads, opts)
        res = want[1]
        if want[0] is None:
            return _finish(ref, res, elem_nodes, trans, node_d0, errors)
        ref.sub = subdivide(frame, want[0])
        ref.rounds += 1
        ref.top[:] = 0.0


class _Refine(Exception):
    """An arc-length point needs more elements: the path is traced again."""


def _arc_pass(ref, loads, opts):
    """One arc-length path on ``ref``'s segments: ``((counts or None, result), errors)``,
    ``counts`` the refined elements per segment where a point needs them (the path
    stops at the first such point: it is traced again on them)."""
    frame0, sub = ref.frame0, ref.sub
    counts = sub.counts.copy()
    errors, last = [], {}

    def check(k, x, lam, st, factor):
        counts[:] = np.maximum(counts, ref.compressed_counts(st))
        if np.any(counts > sub.counts):
            raise _Refine()
        # along the path the point moves normal to it (finite at limit points); at the end,
        # where the answer is read, at the final load
        t = x - last["x"] if last else x
        border = None if lam >= loads[-1] else \
            (sub.frame.load_rate(st), np.where(translation_mask(sub.frame), t, 0.0))
        est = estimate(frame0, sub, x, lam, st, solve=lambda b: factor.factor(st)[0](b), border=border,
                       scale=ref.scale(x, lam, st))
        errors.append(est.value)
        if est.value > ref.tol:
            marked = est.marked()
            counts[marked] = np.maximum(counts[marked], est.ref.counts[marked])
            if np.any(counts > sub.counts):
                raise _Refine()
        last["x"] = x
    try:
        res = solve_path(sub.frame, loads, opts, callback=check)
    except _Refine:
        return (counts, None), None
    return (None, res), np.asarray(errors)


def _finish(ref, res, elem_nodes, trans, node_d0, errors):
    out = _segment_results(ref.sub, res, elem_nodes, trans, node_d0, ref.rounds)
    out["path_error"] = errors
    last = float(errors[-1]) if len(errors) else np.nan
    top = float(np.nanmax(errors)) if len(errors) else np.nan
    out["convergence"] += (f"; error estimate (every segment once refined) at most {top:.1e} along the "
                           f"path, {last:.1e} at the end (tolerance {ref.tol:.1e})")
    if top > ref.tol:
        out["convergence"] += ("; WARNING: the estimate exceeds the tolerance where segments are at their "
                               "cap of elements no shorter than the bending length sqrt(kappa / mu): a "
                               "finer beam model is not meaningful there")
    return out


def _segment_results(sub, res, elem_nodes, trans, node_d0, rounds):
    """The output dict of :func:`solve_nonlinear`, per original segment."""
    n, dim = trans.shape
    x, st = res.x, res.state
    stretch, bend, springs = sub.frame.energies(st, x)
    x0 = x[:sub.n_dof0]
    disp = np.zeros((n, dim))
    free = trans >= 0
    disp[free] = x0[trans[free]]                 # (every node may be fixed: x0 empty)
    if node_d0 is not None:
        disp = np.where(trans >= 0, disp, res.lam * np.asarray(node_d0, float).reshape(n, dim))
    fe = sub.frame.element_forces(st)
    if dim == 3:                                 # the ends' moments in space (spin conjugates)
        fe[:, 3:6], fe[:, 9:12] = sub.frame.end_moments(st)[:, 0], sub.frame.end_moments(st)[:, 1]
    end_forces = sub.segment_end_forces(fe)
    node_f, _ = nodal_sums(elem_nodes, end_forces, n)
    reaction = np.where(trans < 0, node_f, 0.0)
    split = int((sub.counts > 1).sum())
    how = (f"; {split} of {len(sub.counts)} segments split into up to {int(sub.counts.max())} elements"
           + (f" (auto: {rounds} re-split{'s' if rounds != 1 else ''} along the path)"
              if rounds is not None else ""))
    out = dict(displacement=disp, axial_force=sub.segment_mean(st.N), end_forces=end_forces,
               stretch_energy=sub.segment_sum(stretch), spring_energy=springs, reaction=reaction,
               segment_elements=sub.counts, residual=float(res.path["path_residual"][-1]),
               convergence=res.summary() + how, x=x0, x_interior=x[sub.n_dof0:])
    if dim == 2:
        out.update(rotation=np.column_stack([st.d[sub.first, 2], st.d[sub.last, 5]]),
                   shear_force=sub.segment_mean(st.shear), bend_energy=sub.segment_sum(bend),
                   moment=np.column_stack([st.Ma[sub.first], st.Mb[sub.last]]))
    else:
        twist = sub.frame.twist_energy(st)
        out.update(rotation=np.stack([st.d[sub.first, 3:6], st.d[sub.last, 9:12]], axis=1),
                   torque=sub.segment_mean(st.torque), twist_energy=sub.segment_sum(twist),
                   bend_energy=sub.segment_sum(bend - twist),
                   end_force=np.stack([end_forces[:, 0:3], end_forces[:, 6:9]], axis=1),
                   end_moment=np.stack([end_forces[:, 3:6], end_forces[:, 9:12]], axis=1))
    out.update(res.path)
    return out
