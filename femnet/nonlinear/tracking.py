r"""Stability tracked along a path: critical points located, classified and acted on.

:class:`Tracker` is the ``tracker`` of :func:`~femnet.nonlinear.newton.newton_path`
and :func:`~femnet.nonlinear.arclength.arc_length_path` (``NewtonOptions(
on_indefinite="track")``, the default of user problems).  At every converged point
it reads the inertia of the tangent (:func:`~femnet.nonlinear.stability.spectrum`).
When the inertia grows between two points, the critical point between them is
located (the lowest eigenvalue's zero, along the load factor in load control and
along the arc in arc length) and classified:

* a **bifurcation** (critical mode orthogonal to the load rate): with
  ``branch="stable"`` (default) the path switches to the stable branch at the
  second point (:func:`~femnet.nonlinear.stability.switch_branch`: a step along
  the mode and a minimisation), with ``"primary"`` it stays on the primary branch
  and every point beyond counts as unstable (``path_negative > 0``);
* a **limit point**: arc length traces through it (the points beyond it are
  unstable until the path turns stable again); load control cannot pass it and
  stops with an error that names it (its load factor, and that arc length follows it).

Each is an :class:`Event` of the path (``PathResult.events``, the solution's notes).
With ``resolve`` (``segment_elements="auto"``, :mod:`femnet.nonlinear.solve`) a
located critical point is first re-located on segments refined where the critical
mode bends, until its load factor moves by at most ``CRIT_TOL`` of itself; and a
stable point whose lowest mode has almost no stiffness left (:data:`NEAR`) is
refined alike, so that a bifurcation the coarse segments would pass just above
the load (the Euler load of ``K`` cubics is ``K^-4`` high) is found.
"""

import time
from dataclasses import dataclass, replace

import numpy as np

from femnet.errors import FemnetError, FloppyNetworkError
from femnet.nonlinear.corotational3d import NEUTRAL_MARGIN, frame_dim
from femnet.nonlinear.newton import NewtonFailed, NewtonOptions, Tangent, newton, residual_norms
from femnet.nonlinear.stability import (ZERO, classify, load_cosine, locate, mode_step, spectrum,
                                        switch_branch)

#: amplitude of the first point on a bifurcated branch (largest translation, in lengths of the
#: element the mode moves most): the load there tells a rising from a falling branch
BRANCH_STEP = 0.05
#: a stable point whose lowest mode keeps less than this fraction of its material
#: stiffness is near a critical point: its mode's segments are refined (``resolve``)
NEAR = 0.05


@dataclass
class Event:
    """A critical point of the path: ``kind`` (``bifurcation`` | ``limit point``),
    ``load`` its load factor, ``cosine`` its mode's projection on the load rate,
    ``action`` what the path did, ``step`` the point after it, ``change`` the move of
    ``load`` under the last refinement (NaN: not refined)."""

    kind: str
    load: float
    cosine: float
    action: str
    step: int
    change: float = np.nan

    def text(self):
        how = f", within {self.change:.1e} of the next refinement" if np.isfinite(self.change) else ""
        return f"{self.kind} at load factor {self.load:.6g}{how}: {self.action}"


def _minimiser(frame, opts, lam):
    """``y -> (x, state)``: the potential at ``lam`` minimised from ``y``."""
    mopts = NewtonOptions(**{**opts.__dict__, "on_indefinite": "shift", "modified": False,
                             "arc_length": False})

    def minimise(y):
        x, st, _ = newton(frame, y, lam, mopts, Tangent(frame, mopts))
        return x, st
    return minimise


def _timed(method):
    """``method`` of :class:`Tracker` with its wall time added to ``seconds``."""
    def wrapper(self, *args, **kw):
        t0 = time.perf_counter()
        try:
            return method(self, *args, **kw)
        finally:
            self.seconds += time.perf_counter() - t0
    wrapper.__doc__, wrapper.__name__ = method.__doc__, method.__name__
    return wrapper


#: a located sign change whose eigenvalue is still above this fraction of the bracket's
#: is a jump between branches, not a critical point (an imperfect fibre near P_E: its
#: stable branch keeps 1.3e-9 up to the jump, the other branch -2e-9)
JUMP = 1e-2


def _continue(frame, x, a, b, opts, tangent, halvings=6):
    """Equilibrium at load factor ``b`` continued from ``(x, a)`` in substeps, halved
    where Newton fails (at most ``halvings`` times); raises ``NewtonFailed``."""
    l, step, cuts = a, b - a, 0
    while l < b:
        dl = min(step, b - l)
        try:
            x, st, _ = newton(frame, x, l + dl, opts, tangent)
        except NewtonFailed:
            cuts += 1
            if cuts > halvings:
                raise
            step = 0.5 * dl
            continue
        l = b if dl == b - l else l + dl
    return x, st


class Tracker:
    """Stability of the converged points of one path (module text).

    ``branch``: ``stable`` | ``primary``; ``resolve(kind, spec, x, lam, st, start, value,
    previous)`` (optional) returns a refined model, as the ``adapt`` hook of
    :func:`~femnet.nonlinear.path.solve_path` does, or None where the critical point
    (``kind="critical"``, ``value`` its load factor) or the near-critical mode
    (``"near"``, ``value`` the stiffness fraction it keeps) is resolved (``previous``
    the value before the last refinement, None at the first).
    """

    def __init__(self, branch="stable", resolve=None):
        self.branch, self.resolve = branch, resolve
        self.negative = 0            #: inertia of the last accepted point
        self.lowest = np.nan         #: its lowest scaled eigenvalue
        self.events = []
        self._previous = None        #: (step, value) of the last resolve round
        self.evaluations = 0         #: converged states spent locating critical points
        self.seconds = 0.0           #: wall time of the checks (spectra, locating, switching)

    def _accept(self, spec):
        self.negative, self.lowest = spec.negative, spec.lowest

    def _resolved(self, kind, k, spec, x, lam, st, start):
        """None, or the refined model ``resolve`` asks for (and the change found)."""
        if self.resolve is None:
            return None, np.nan
        prev = self._previous[1] if self._previous is not None and self._previous[0] == (kind, k) else None
        value = lam if kind == "critical" else _margin(spec, st)
        changed = self.resolve(kind, spec, x, lam, st, start, value, prev)
        if changed is not None:
            self._previous = ((kind, k), value)
            return changed, np.nan
        self._previous = None
        return None, (abs(value - prev) if prev is not None else np.nan)

    # -- load control ---------------------------------------------------------
    @_timed
    def check(self, k, frame, x, lam, st, start, opts, tangent, can_cut=False):
        """After target ``k`` converged at ``(x, lam)`` from ``start = (x0, lam0, st0)``:
        None, ``("state", x, st)`` (the branch switched), ``("model", changed)`` or, where
        the inertia grew without a critical point between (the step landed on another,
        unstable branch) and ``can_cut``, ``("cut",)``: the target again in shorter steps."""
        spec = spectrum(frame, st)
        if spec.negative <= self.negative:
            if self.resolve is not None and spec.negative == 0 and _margin(spec, st) < NEAR \
                    and not _neutral(frame, spec, st):
                changed, _ = self._resolved("near", k, spec, x, lam, st, start)
                if changed is not None:
                    return ("model", changed)
            self._accept(spec)
            return None
        x0, lam0, _ = start
        known = {lam0: x0}                  # converged from the start: the path's own points

        def converge(l):
            # continued from the nearest point below, never guessed from the target's state:
            # that may lie on another branch (the complementary branch of an imperfect
            # column, with a limit point of its own), and a chord guess of a large
            # rotation fails
            lo = max(t for t in known if t <= l)
            y, s_l = _continue(frame, known[lo], lo, l, opts, tangent)
            known[l] = y
            return y, s_l
        try:
            # the target continued from the start: where that state is stable, the step
            # landed on another branch and there is no critical point on the path between
            try:
                end = converge(lam)
            except NewtonFailed:
                raise _NoCritical() from None
            if spectrum(frame, end[1]).negative <= self.negative:
                raise _NoCritical()
            lam_c, x_c, st_c, spec_c = self._locate(frame, converge, lam0, lam, (x0, frame.state(x0, lam0)),
                                                    end, self.negative)
            spec_c = _crossing(spec_c, self.negative)
        except _NoCritical:
            if can_cut:
                return ("cut",)
            return self._jumped(k, frame, x, lam, spec, opts)
        kind = classify(spec_c, frame.load_rate(st_c))
        changed, change = self._resolved("critical", k, spec_c, x_c, lam_c, st_c, start)
        if changed is not None:
            return ("model", changed)
        cos = load_cosine(spec_c, frame.load_rate(st_c))
        if kind == "limit point":
            err = FloppyNetworkError(
                f"limit point (the load factor's maximum) at load factor {lam_c:.6g} (step {k + 1}): load "
                f"control cannot pass it; arc-length continuation follows the path through it")
            err.load_factor, err.load_factor_failed = lam_c, lam
            raise err
        return self._bifurcation(k, frame, x, lam, spec, lam_c, cos, change, opts, tangent, x_c, spec_c)

    def diagnose(self, frame, x, lam, st, lam_failed, k, exc):
        """Where load control cannot go on from ``(x, lam)`` to ``lam_failed``: raise the
        error naming a limit point if the lowest mode there has almost no stiffness
        left and lies along the load; else return (the caller reports the failure)."""
        st = frame.state(x, lam) if st is None else st
        spec = spectrum(frame, st)
        q = frame.load_rate(st)
        if spec.negative == 0 and _margin(spec, st) < NEAR and classify(spec, q) == "limit point":
            err = FloppyNetworkError(
                f"limit point (the load factor's maximum) between load factors {lam:.6g} and "
                f"{lam_failed:.6g} (step {k + 1}): the lowest mode of the tangent keeps "
                f"{_margin(spec, st):.1e} of its stiffness at {lam:.6g} and lies along the load "
                f"(cosine {load_cosine(spec, q):.2f}); load control cannot pass it, arc-length "
                f"continuation follows the path through it ({exc})")
            err.load_factor, err.load_factor_failed = lam, lam_failed
            raise err from None

    def _jumped(self, k, frame, x, lam, spec, opts):
        """A target that lands on an unstable branch however short its steps: the stable
        state reached from it along the unstable mode."""
        try:
            y, st_y, sign = switch_branch(frame, x, lam, spec, _minimiser(frame, opts, lam))
        except (NewtonFailed, FemnetError) as exc:
            raise FemnetError(f"load step {k + 1} ends on an unstable equilibrium at load factor "
                              f"{lam:.6g} and leaving it failed ({exc})") from None
        self.events.append(Event("unstable step", lam, np.nan, "no critical point before it: the "
                                 "stable state along the unstable mode taken", k))
        self._accept(spectrum(frame, st_y))
        return ("state", y, st_y)

    def _bifurcation(self, k, frame, x, lam, spec, lam_c, cos, change, opts, tangent, x_c, spec_c,
                     arc=False):
        """At a bifurcation located at ``(x_c, lam_c)`` (mode ``spec_c.mode``), the path
        being at ``(x, lam)`` beyond it: None (stay: ``branch="primary"``, or already
        unstable), or the state to go on from on the bifurcated branch (module text)."""
        if self.branch == "primary" or self.negative > 0:
            what = "primary branch kept, unstable beyond" if self.branch == "primary" else \
                "on an unstable branch: not switched"
            self.events.append(Event("bifurcation", lam_c, cos, what, k, change))
            self._accept(spec)
            return None
        sides = []
        for sign in (1.0, -1.0):
            # the load at two amplitudes on each side: its change says whether the branch
            # rises there (independent of how closely lam_c was located)
            try:
                y, l_y, st_y = bifurcated_point(frame, tangent, x_c, lam_c, spec_c.mode, sign * BRANCH_STEP,
                                                opts)
                _, l_2, _ = bifurcated_point(frame, tangent, x_c, lam_c, spec_c.mode, 2 * sign * BRANCH_STEP,
                                             opts, start=(y, l_y))
            except (NewtonFailed, FemnetError):
                continue
            sides.append((l_2 - l_y, sign, y, l_y, st_y))
        if not sides:
            raise FemnetError(f"bifurcation at load factor {lam_c:.6g} (step {k + 1}): no point of the "
                              f"bifurcated branch converged along the critical mode")
        rise, sign, y, l_y, st_y = max(sides, key=lambda t: (t[0] > 0, t[0] if t[0] <= 0 else 0, t[1]))
        side = f"along {'+' if sign > 0 else '-'} the critical mode"
        if arc:
            how = "the load rises on it" if rise > 0 else "the load falls on it: unstable"
            self.events.append(Event("bifurcation", lam_c, cos, f"bifurcated branch followed ({how}; "
                                     f"{side})", k, change))
            self._accept(spectrum(frame, st_y))
            return ("state", y, l_y, st_y, y - x_c)
        if not rise > 0:
            err = FloppyNetworkError(
                f"bifurcation at load factor {lam_c:.6g} (step {k + 1}) where the load falls on both "
                f"sides of the bifurcated branch (an unstable-symmetric bifurcation: the structure "
                f"snaps there); load control cannot pass it, arc-length continuation "
                f"follows the bifurcated branch")
            err.load_factor, err.load_factor_failed = lam_c, lam
            raise err
        try:
            y, st_y = _minimiser(frame, opts, lam)(y)
        except (NewtonFailed, FemnetError) as exc:
            raise FemnetError(f"bifurcation at load factor {lam_c:.6g} (step {k + 1}): the switch to "
                              f"the stable branch failed ({exc})") from None
        s = spectrum(frame, st_y)
        if s.negative:
            raise FemnetError(f"bifurcation at load factor {lam_c:.6g} (step {k + 1}): the state reached "
                              f"on the bifurcated branch is not stable either ({s.negative} negative "
                              f"eigenvalues)")
        self.events.append(Event("bifurcation", lam_c, cos, f"stable branch followed ({side})", k, change))
        self._accept(s)
        return ("state", y, st_y)

    def _locate(self, frame, converge, a, b, end_a, end_b, index=0):
        """``(t_c, x_c, state_c, spectrum_c)`` of the zero in ``(a, b)`` of the eigenvalue
        ``index`` (ascending; the one whose sign changes) (``end_a``, ``end_b``: ``(x,
        state)`` there); ``converge(t) -> (x, state)`` on the path (the load factor, or
        the fraction of an arc step)."""
        cache = {a: (*end_a, spectrum(frame, end_a[1])), b: (*end_b, spectrum(frame, end_b[1]))}

        def mu(t):
            if t not in cache:
                y, s_t = converge(t)
                self.evaluations += 1
                cache[t] = (y, s_t, spectrum(frame, s_t))
            # shifted by ZERO: negative exactly where the inertia counts the eigenvalue
            return cache[t][2].value(index) + ZERO
        try:
            if not mu(a) * mu(b) < 0:          # (NaN too: not computed)
                raise _NoCritical()
            t = locate(mu, a, b)
            # a zero on the path: some state converged between has b's sign, and it is a
            # zero, not a jump between two branches
            if not any(mu(u) * mu(b) > 0 for u in cache if u not in (a, b)) or \
                    abs(mu(t)) > JUMP * max(abs(mu(a)), abs(mu(b))):
                raise _NoCritical()
        except NewtonFailed:
            raise _NoCritical() from None
        y, s_t, sp = cache[t]
        return t, y, s_t, sp

    # -- arc length -----------------------------------------------------------
    @_timed
    def check_arc(self, k, frame, x, lam, st, start, step, opts, factor):
        """After arc step ``k`` to ``(x, lam)`` from ``start = (x0, lam0)``; ``step(t) ->
        (x, lam, state)`` re-runs the step ``t`` of its length.  None or ``("state", x,
        lam, st, direction)`` (the branch switched; ``direction`` for the next predictor)."""
        spec = spectrum(frame, st)
        if spec.negative == self.negative:
            self._accept(spec)
            return None
        x0, lam0 = start
        lams = {0.0: lam0, 1.0: lam}

        def converge(t):
            y, l, s_t = step(t)
            lams[t] = l
            return y, s_t
        grew = spec.negative > self.negative
        try:
            i = min(self.negative, spec.negative)
            t_c, x_c, st_c, spec_c = self._locate(frame, converge, 0.0, 1.0, (x0, frame.state(x0, lam0)),
                                                  (x, st), i)
            spec_c = _crossing(spec_c, i)
        except _NoCritical:
            return ("cut",)
        lam_c = lams[t_c]
        q = frame.load_rate(st_c)
        kind, cos = classify(spec_c, q), load_cosine(spec_c, q)
        if kind == "limit point" or not grew:
            what = "unstable" if spec.negative else "stable"
            self.events.append(Event(kind, lam_c, cos, f"traced through ({what} beyond)", k))
            self._accept(spec)
            return None
        return self._bifurcation(k, frame, x, lam, spec, lam_c, cos, np.nan, opts, factor, x_c, spec_c,
                                 arc=True)


def bifurcated_point(frame, tangent, x_c, lam_c, mode, xi, opts, start=None):
    """``(x, lam, state)``: the equilibrium at amplitude ``xi`` along ``mode`` from the
    critical point ``(x_c, lam_c)`` (``mode`` scaled by
    :func:`~femnet.nonlinear.stability.mode_step`: ``xi`` is the largest translation in
    element lengths), the load factor free (bordered Newton on ``R = 0`` and ``v . (x -
    x_c) / (v . v) = xi``, from ``start = (x, lam)`` or the critical point moved along the
    mode); ``tangent.factor(state)`` factors (LU where indefinite)."""
    v = mode_step(frame, mode)
    vv = float(v @ v)
    x, lam = (x_c + xi * v, lam_c) if start is None else start
    for _ in range(opts.max_iter):
        R, st = frame.residual(x, lam)
        g = float(v @ (x - x_c)) / vv - xi
        rel, e_scale = residual_norms(frame, R, st, lam, x)
        if rel <= opts.tol_force and abs(g) <= 1e-12 * abs(xi):
            return x, lam, st
        solve, _ = tangent.factor(st)
        a, b = solve(-R), solve(frame.load_rate(st))
        den = float(v @ b) / vv
        if den == 0:
            raise NewtonFailed("the mode's amplitude does not move with the load")
        dlam = -(g + float(v @ a) / vv) / den
        x, lam = x + a + dlam * b, lam + dlam
    raise NewtonFailed(f"the point of the bifurcated branch did not converge in {opts.max_iter} iterations")


def _crossing(spec, i):
    """``spec`` with its eigenpair ``i`` (the one that crosses zero) first."""
    order = np.r_[i, np.delete(np.arange(len(spec.values)), i)]
    return replace(spec, values=spec.values[order], vectors=spec.vectors[:, order])


class _NoCritical(Exception):
    """The lowest eigenvalue has no zero between two points of one branch."""


def _neutral(frame, spec, st):
    """Whether the lowest mode of a 3D frame is neutral (keeps at most
    :data:`~femnet.nonlinear.corotational3d.NEUTRAL_MARGIN` of its material stiffness:
    a bending plane turning about a symmetry axis, :func:`~femnet.nonlinear.corotational3d.regularised`);
    refining cannot resolve it.  Never in 2D."""
    return frame_dim(frame) == 3 and abs(_margin(spec, st)) <= NEUTRAL_MARGIN


def _margin(spec, st):
    """Fraction of its material stiffness the lowest mode keeps (1 - P / P_cr of a
    column; 0 at the critical point).  NaN where no mode was computed."""
    if spec.mode is None or spec.material is None:
        return np.nan
    v = spec.mode * spec.scale
    den = float(v @ (spec.material @ v))
    return float(spec.lowest * (v @ v) / den) if den > 0 else np.nan
