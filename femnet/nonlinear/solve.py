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

``segment_elements="auto"`` (the default) splits along the path
(:class:`~femnet.nonlinear.segments.AdaptiveSegments`): every segment whose
compression reaches :data:`~femnet.nonlinear.segments.AUTO_FORCE` of its
pinned Euler load ``pi^2 kappa / l^2`` at a converged step is split into
:data:`~femnet.nonlinear.segments.SOLVE_ELEMENTS` elements and the step
solved again (with ``arc_length``, whose model stays fixed along a path, the
path is traced again with the flagged segments split).  So a segment pushed
towards its buckling load is resolved (its bifurcation found within 1 %,
tests/test_buckling.py), and a problem whose segments stay far from
buckling costs one path.  After a step without such a split, segments in
tension whose bending boundary layers their elements overstate by more
than :data:`~femnet.nonlinear.segments.TENSION_TOL` of the layers' own
energy are refined (:meth:`~femnet.nonlinear.segments.AdaptiveSegments.refine`,
``tension_scope="segment"``: every segment's moments are reported), the
state carried over and re-converged at the same load.  A fixed count that leaves a
segment so compressed with fewer elements is warned about in ``convergence``.
"""

import numpy as np

from femnet.errors import FemnetError
from femnet.frame.forces import nodal_sums
from femnet.nonlinear.newton import NewtonOptions
from femnet.nonlinear.path import solve_path
from femnet.nonlinear.segments import AUTO_FORCE, SOLVE_ELEMENTS, AdaptiveSegments, segment_counts


def solve_nonlinear(frame, elem_nodes, trans, steps=10, node_d0=None, options=None,
                    segment_elements="auto"):
    """Solve ``frame`` to load factor 1 in ``steps`` increments.

    Parameters
    ----------
    frame : Frame (one element per segment)
    elem_nodes : (e, 2) node index of each element end
    trans : (n, 2) translation dofs of each node (-1: fixed)
    steps : int, number of equal load-factor increments (substeps are added as needed)
    node_d0 : (n, 2) prescribed translations of fixed nodes at load factor 1
    options : NewtonOptions (default: limit points raise FloppyNetworkError;
        ``arc_length=True``: continuation through them, the first step ``1/steps`` of
        the load, ``path_*`` one entry per arc-length step)
    segment_elements : int or ``"auto"``, elements per segment (module text)
    """
    if int(steps) < 1:
        raise FemnetError(f"steps must be >= 1 (got {steps})")
    elem_nodes = np.asarray(elem_nodes, dtype=np.int64)
    trans = np.asarray(trans, dtype=np.int64)
    n = len(trans)
    if elem_nodes.shape != (len(frame.vectors), 2) or trans.shape != (n, 2) \
            or elem_nodes.min(initial=0) < 0 or elem_nodes.max(initial=0) >= n:
        raise FemnetError("element node map and translation dofs do not match the frame")
    opts = options or NewtonOptions()
    loads = np.arange(1, int(steps) + 1) / int(steps)
    auto = isinstance(segment_elements, str) and segment_elements == "auto"
    counts = segment_counts(frame, segment_elements)
    while True:
        adaptive = AdaptiveSegments(frame, SOLVE_ELEMENTS, counts=counts, tension_scope="segment")
        peak = np.zeros(len(counts), bool)

        def track(k, x, lam, st, *_):
            peak[:] |= adaptive.flagged(st)

        # arc-length continuation keeps its model along the path: the flagged segments
        # are split and the path is traced again
        arc = auto and opts.arc_length
        res = solve_path(adaptive.sub.frame, loads, opts, callback=track,
                         adapt=adaptive.adapt if auto and not arc else None)
        if not (arc and peak.any()):
            break
        counts = np.where(peak, SOLVE_ELEMENTS, counts)
    sub = adaptive.sub
    out = _segment_results(sub, res, elem_nodes, trans, node_d0, adaptive.splits if auto else None)
    if peak.any():
        out["convergence"] += (f"; WARNING: {int(peak.sum())} segments carried an axial force of "
                               f"{AUTO_FORCE:g} of their Euler load or more with fewer than {SOLVE_ELEMENTS} "
                               f"elements, which do not resolve their buckling or tension stiffening "
                               f"(segment_elements='auto' does)")
    return out


def _segment_results(sub, res, elem_nodes, trans, node_d0, rounds):
    """The output dict of :func:`solve_nonlinear`, per original segment."""
    n = len(trans)
    x, st = res.x, res.state
    stretch, bend, springs = sub.frame.energies(st, x)
    x0 = x[:sub.n_dof0]
    disp = np.zeros((n, 2))
    free = trans >= 0
    disp[free] = x0[trans[free]]                 # (every node may be fixed: x0 empty)
    if node_d0 is not None:
        disp = np.where(trans >= 0, disp, res.lam * np.asarray(node_d0, float).reshape(n, 2))
    end_forces = sub.segment_end_forces(sub.frame.element_forces(st))
    node_f, _ = nodal_sums(elem_nodes, end_forces, n)
    reaction = np.where(trans < 0, node_f, 0.0)
    split = int((sub.counts > 1).sum())
    how = (f"; {split} of {len(sub.counts)} segments split into up to {int(sub.counts.max())} elements"
           + (f" (auto: {rounds} re-split{'s' if rounds != 1 else ''} along the path)"
              if rounds is not None else ""))
    out = dict(displacement=disp, rotation=np.column_stack([st.d[sub.first, 2], st.d[sub.last, 5]]),
               axial_force=sub.segment_mean(st.N), shear_force=sub.segment_mean(st.shear),
               moment=np.column_stack([st.Ma[sub.first], st.Mb[sub.last]]), end_forces=end_forces,
               stretch_energy=sub.segment_sum(stretch), bend_energy=sub.segment_sum(bend),
               spring_energy=springs, reaction=reaction, segment_elements=sub.counts,
               residual=float(res.path["path_residual"][-1]), convergence=res.summary() + how,
               x=x0, x_interior=x[sub.n_dof0:])
    out.update(res.path)
    return out
