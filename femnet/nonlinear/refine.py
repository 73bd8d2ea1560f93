r"""``segment_elements="auto"`` of user problems: segments refined along the path until the
error estimate holds, and where a critical point needs it.

:class:`Refiner` holds the current :class:`~femnet.nonlinear.segments.Subdivision` of a
one-element-per-segment frame and serves two hooks of
:func:`~femnet.nonlinear.path.solve_path`:

* :meth:`Refiner.adapt`, after every converged target: (i) every *span* (segments
  joined at plain fibre nodes: one rotation, free translations, no load; a fibre
  between crosslinks or supports) whose mean compression reaches
  :data:`~femnet.nonlinear.segments.AUTO_FORCE` of its pinned Euler load ``pi^2
  kappa / L_span^2`` gets at least :data:`SPAN_ELEMENTS` elements (a span of ``K``
  cubics buckles ``K^-4`` too late: one element at ``1.22 P_E``, so a straight
  segment would never buckle), and so does every segment compressed alike; (ii) the
  error estimate (:mod:`femnet.nonlinear.estimate`) is computed, and while it exceeds
  ``tol`` (:data:`~femnet.nonlinear.estimate.ERROR_TOL`) the marked segments get twice
  their elements.  The state is carried over (new nodes on the old cubics, then
  relaxed with the original dofs held: :func:`~femnet.nonlinear.estimate.relax_interior`)
  and re-converged at the same load.
* :meth:`Refiner.resolve`, the stability tracker's (:mod:`femnet.nonlinear.tracking`):
  at a located critical point, or at a stable point close to one, the segments that
  carry the critical mode's bending get twice their elements, until the critical
  load factor (or the stiffness left in the mode) moves by at most ``tol``.
"""

import numpy as np

from femnet.frame.graph import component_labels
from femnet.nonlinear.corotational3d import BEND_ROWS, end_layout, frame_dim
from femnet.nonlinear.estimate import (ERROR_TOL, MARK_FRACTION, estimate, magnitudes, refined_state,
                                       relax_interior, tangent_solver)
from femnet.nonlinear.segments import (AUTO_FORCE, force_ratio, force_ratio_scale, map_state, max_elements,
                                      subdivide, tension_counts)

#: with ``skip``: a target is not estimated where the last estimate, at most this factor
#: of the load factor below, was below :data:`SKIP_BELOW` of the tolerance: an error that
#: grows like lam^3 stays below the tolerance (measured: the stress estimate of a shear
#: curve, L/l_c 15, lambda/L 0.191, grows as gamma^2.0-3.0 between steps of 1.68x)
SKIP_RATIO = 2.0
SKIP_BELOW = 0.1
#: a compression split along the path also splits the segments at this fraction of the
#: threshold (measured, docs/nonlinear.md: fewer rounds, the same curves)
BATCH_FORCE = 0.5
#: elements a compressed span gets at least (its Euler load to 5e-4 pinned: docs/nonlinear.md)
SPAN_ELEMENTS = 4


def spans(frame, elem_nodes, trans):
    """(m,) span label of every segment of the one-element-per-segment ``frame``: segments
    meet inside a span at nodes with exactly two segment ends that share their rotation
    dof, with free translations and no dead load (``elem_nodes`` (m, 2) the end nodes,
    ``trans`` (n, dim) the translation dofs, -1 fixed)."""
    m, n = len(elem_nodes), len(trans)
    ends = np.asarray(elem_nodes, np.int64).ravel()
    _, cols, _ = end_layout(frame_dim(frame))
    nr = len(cols) // 2
    rot = frame.edofs[:, cols].reshape(2 * m, nr)          # (2 m, rotation components) per end
    deg = np.bincount(ends, minlength=n)
    tr = np.asarray(trans, np.int64)
    ok = tr >= 0
    f = np.append(np.abs(frame.f), 0.0)                  # fixed dofs read the 0 at the end
    loaded = (f[np.where(ok, tr, frame.n_dof)] > 0).any(axis=1)
    order = np.argsort(ends, kind="stable")
    first = np.searchsorted(ends[order], np.arange(n))
    inner = np.flatnonzero((deg == 2) & ok.all(axis=1) & ~loaded)
    a, b = order[first[inner]], order[first[inner] + 1]
    join = ((rot[a] == rot[b]) & (rot[a] >= 0)).all(axis=1)
    # a moment load sits on the rotation dofs: such a node ends the span
    join &= (f[np.where(rot[a] >= 0, rot[a], frame.n_dof)] == 0).all(axis=1)
    return component_labels(m, a[join] // 2, b[join] // 2)


class Refiner:
    """The adaptive segments of one path (module text).

    ``frame0`` the one-element-per-segment frame, ``span`` (m,) its span labels
    (:func:`spans`; None: every segment its own), ``counts`` the starting elements
    per segment, ``tol`` the estimate's tolerance (0: no estimate), ``end`` the
    path's last load factor, ``split`` the elements a compressed span gets (at least),
    ``measure(est, sub, x, lam, st)`` the relative error an :class:`Estimate` means for
    the quantities of the study (default :attr:`Estimate.value`), ``compression`` the
    compression, in pinned Euler loads, from which a span is split along the path (0:
    never), ``tension_tol`` and
    ``tension_scope`` the tension refinement of
    :func:`~femnet.nonlinear.segments.tension_counts` (0: none); ``rates(sub, K, solve)``
    (optional; ``K`` the tangent at the state, ``solve`` its factor's): the path rates
    of the segments' end values, for an estimate of
    ``dPi/dlam`` alone (:func:`~femnet.nonlinear.estimate.estimate`); ``skip``: no
    estimate at a target within :data:`SKIP_RATIO` of the load factor of the last one,
    when that was below :data:`SKIP_BELOW` of the tolerance (the last target is always
    estimated).  ``relax``: carry
    states over relaxed (:func:`~femnet.nonlinear.estimate.relax_interior`), else on
    the old cubics only (the rule of shear files written before the estimate).

    ``sub`` the current subdivision, ``rounds`` how many times it changed along the
    path, ``last`` the estimate of the last accepted point and ``estimates`` the
    relative estimate of every accepted target (by target index).
    """

    def __init__(self, frame0, span=None, counts=None, tol=ERROR_TOL, end=1.0, split=SPAN_ELEMENTS,
                 measure=None, compression=AUTO_FORCE, tension_tol=0.0, tension_scope="segment", relax=True,
                 rates=None, skip=False):
        m = len(frame0.l0)
        self.frame0, self.tol, self.end = frame0, float(tol), float(end)
        self.span = np.arange(m) if span is None else np.asarray(span)
        self.split, self.measure, self.compression = int(split), measure, compression
        self.tension_tol, self.tension_scope, self.relax = float(tension_tol), tension_scope, relax
        self.rates, self.skip, self._last_ok = rates, skip, None
        self.top = np.zeros(4)           #: largest magnitudes along the path (:meth:`scale`)
        self.sub = subdivide(frame0, np.ones(m, np.int64) if counts is None else counts)
        self.cap = max_elements(frame0)
        self.rounds = 0
        self.last = None
        self.estimates = {}
        ns = int(self.span.max(initial=-1)) + 1
        self._span_length = np.bincount(self.span, frame0.l0, minlength=ns)
        kap = np.full(ns, np.inf)
        np.minimum.at(kap, self.span, frame0.kappa)
        self._span_euler = np.pi ** 2 * kap / self._span_length ** 2

    def _carry(self, new, x, lam, changed):
        y = map_state(self.sub, new, x, lam)
        # (relaxed roughly: Newton re-converges the whole frame next)
        return relax_interior(new, y, lam, segments=changed, tol=1e-6) if self.relax else y

    def _change(self, counts, x, lam, x_start, lam_start):
        """The ``adapt`` return value for new ``counts``: the states carried over and
        re-converged at ``lam``."""
        new = subdivide(self.frame0, counts)
        changed = np.flatnonzero(counts != self.sub.counts)
        y, y0 = self._carry(new, x, lam, changed), self._carry(new, x_start, lam_start, changed)
        self.sub = new
        self.rounds += 1
        return new.frame, y, lam, y0

    def presplit(self, force, threshold=AUTO_FORCE):
        """Before the path (no state to carry over): ``split`` elements on the segments
        whose predicted axial force ``force`` (m,) reaches ``threshold`` of their pinned
        Euler load in either sign."""
        flag = np.abs(np.asarray(force, float)) / force_ratio_scale(self.sub) >= threshold
        target = np.minimum(self.split, self.cap)
        self.sub = subdivide(self.frame0, np.where(flag, np.maximum(target, self.sub.counts), self.sub.counts))

    def flagged(self, st, tension=np.inf):
        """(m,) segments of fewer than ``split`` elements compressed to :data:`AUTO_FORCE`
        of their pinned Euler load at the state ``st`` (or stretched to ``tension`` of it)."""
        ratio = force_ratio(self.sub, st)
        return ((ratio >= AUTO_FORCE) | (-ratio >= tension)) & (self.sub.counts < np.minimum(self.split, self.cap))

    def compressed_counts(self, st, threshold=AUTO_FORCE):
        """(m,) elements each segment needs for its compression (span and own) at
        ``threshold`` of the pinned Euler load."""
        sub, f0 = self.sub, self.frame0
        N = sub.segment_mean(st.N)
        ns = len(self._span_length)
        span_N = np.bincount(self.span, N * f0.l0, minlength=ns) / self._span_length
        hot = -span_N[self.span] >= threshold * self._span_euler[self.span]
        want = np.where(hot, np.ceil(self.split * f0.l0 / self._span_length[self.span]), 1)
        own = -N >= threshold * np.pi ** 2 * f0.kappa / f0.l0 ** 2
        want = np.maximum(want, np.where(own, self.split, 1))
        return np.minimum(want.astype(np.int64), self.cap)

    def adapt(self, k, x, lam, st, x_start, lam_start, tangent=None):
        """The ``adapt`` hook (module text): compression, tension, then the estimate (its
        solve with the factor of the minimisation's stability check at this state where
        ``tangent`` holds one)."""
        if self.compression:
            want = np.maximum(self.compressed_counts(st, self.compression), self.sub.counts)
            if np.any(want > self.sub.counts):
                # the segments on their way there in the same round (each round costs a
                # re-convergence and a new factor pattern)
                want = np.maximum(want, self.compressed_counts(st, BATCH_FORCE * self.compression))
                return self._change(want, x, lam, x_start, lam_start)
        if self.tension_tol > 0:
            counts = tension_counts(self.sub, st, self.tension_tol, self.tension_scope, self.cap)
            if counts is not None:
                return self._change(counts, x, lam, x_start, lam_start)
        if not self.tol > 0:
            return None
        if self.skip and self._last_ok is not None and lam < self.end:
            lam_e, value_e = self._last_ok
            if value_e < SKIP_BELOW * self.tol and 0 < lam_e and lam <= SKIP_RATIO * lam_e:
                self.estimates[k] = np.nan          # not estimated here (far below, close by)
                return None
        minimum = getattr(tangent, "minimum", None)
        K, solve = minimum if minimum is not None else (None, None)
        if self.rates is not None and solve is None:
            K = self.sub.frame.tangent(st)
            solve = tangent_solver(self.sub.frame, st, K)
        est = estimate(self.frame0, self.sub, x, lam, st, scale=self.scale(x, lam, st), solve=solve,
                       rates=None if self.rates is None else self.rates(self.sub, K, solve))
        self.last = est
        value = est.value if self.measure is None else self.measure(est, self.sub, x, lam, st)
        if value > self.tol:
            marked = est.marked()
            if len(marked):
                new, y = refined_state(self.frame0, self.sub, x, lam, est, marked)
                y0 = map_state(self.sub, new, x_start, lam_start)
                self.sub = new
                self.rounds += 1
                return new.frame, y, lam, y0
        self.estimates[k] = value
        self._last_ok = (lam, value)
        return None

    def scale(self, x, lam, st):
        """The magnitudes the estimate at ``(x, lam)`` is relative to: those of the state
        itself at the path's end (the answer), the largest of the path so far before it."""
        own = magnitudes(self.sub, x, lam, st)
        self.top = np.maximum(self.top, own)
        return own if lam >= self.end else self.top

    def resolve(self, kind, spec, x, lam, st, start, value, previous):
        """The stability tracker's hook: refine where the critical mode bends, or None
        where ``value`` (the critical load factor, ``kind="critical"``, or the stiffness
        fraction the mode keeps, ``"near"``) moved by at most ``tol`` (of itself) since
        ``previous`` (the value before the last refinement; None: not refined yet)."""
        if previous is not None:
            moved = abs(value - previous)
            if moved <= (self.tol * abs(value) if kind == "critical" else min(self.tol, 0.25 * abs(value))):
                return None
        sub = self.sub
        K = sub.frame.tangent(st, material_only=True)
        d = sub.frame.gather(spec.mode)
        e = len(d)
        # the mode's bending energy (the material terms on the end rotations) per segment
        rows = slice(1, 3) if frame_dim(sub.frame) == 2 else BEND_ROWS
        bend = 0.5 * np.einsum("er,er->e", K.k[:e, rows], np.einsum("erj,ej->er", K.F[:e, rows], d) ** 2)
        seg = sub.segment_sum(bend)
        seg[sub.counts >= self.cap] = 0.0
        if not seg.sum() > 0:
            return None
        order = np.argsort(-seg)
        n = int(np.searchsorted(np.cumsum(seg[order]), MARK_FRACTION * seg.sum()) + 1)
        counts = sub.counts.copy()
        counts[order[:n]] = np.minimum(2 * counts[order[:n]], self.cap[order[:n]])
        x0, lam0, _ = start
        changed = self._change(counts, x, lam, x0, lam0)
        # near a critical point the target is re-converged; past one it is solved again
        # from its start, where the refined segments may buckle at their own load
        return changed if kind == "near" else (changed[0], changed[3], lam0, changed[3])
