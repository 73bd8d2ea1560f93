r"""Arc-length continuation (Crisfield's cylindrical method) through limit points.

Load control (:func:`~femnet.nonlinear.newton.newton_path`) stops where the
load factor ``lam`` peaks: past a limit point there is no equilibrium at a
higher load nearby.  Here ``lam`` is an unknown and each step advances a
fixed distance ``dl`` along the path, measured in the translation dofs only
(the *cylindrical* constraint ``||Dx||_T = dl``, ``Dx`` the increment of the
step, ``T`` the translations: lengths, so rotations and forces need no
scaling), so the load may fall (snap-through) and rise again.

Each corrector iteration factors the consistent tangent once through
:func:`femnet.solvers.make_solver` and solves two right-hand sides with that
factor (the bordered solve):

.. math::

    K_t\,[\delta x_R,\ \delta x_q] = [-R,\ q], \qquad
    q = -\partial R / \partial\lambda = f - \textstyle\sum_e P_e^T K_e d0_e ,

then ``dx = dx_R + dlam dx_q`` with ``dlam`` the root of the quadratic
constraint ``||Dx + dx_R + dlam dx_q||_T^2 = dl^2`` whose new increment
makes the smaller angle with the old one (Crisfield 1981; a negative
discriminant cuts the step).  The predictor ``dlam = +-dl / ||dx_q||_T`` takes
the sign of ``Dx_prev . dx_q`` (the previous step's increment), so the path
turns at a limit point instead of reversing.  On the unstable branch the
tangent is indefinite: Cholesky (the configured solver) refuses it and the
same factorization is redone by symmetric-mode LU (``superlu``), counted in
``path_shifted`` (iterations with an indefinite tangent).

Convergence per step: the relative residual force and the energy increment
of :mod:`~femnet.nonlinear.newton` (no rounding-floor acceptance here).
Step adaptation: ``dl`` is scaled by ``sqrt(arc_iterations / iterations)``
(between 0.5 and 2) after each step, halved on failure (up to ``max_cuts``
times in a row).  The first ``dl`` is the one of the first load increment.
The path ends at the first step that reaches the final load factor, which is
then met exactly by a load-controlled Newton solve from the interpolated
state.
"""

import numpy as np

from femnet.errors import FemnetError, FloppyNetworkError, IllConditionedError
from femnet.nonlinear.corotational3d import regularised, translation_mask
from femnet.nonlinear.newton import (PATH_KEYS, TRACK_SOLVES, NewtonFailed, PathResult, newton,
                                     path_arrays, record_step, relative_floor, residual_norms,
                                     stability_info)
from femnet.solvers.base import make_solver

#: factor options of the indefinite fallback (its residual is the Newton residual)
_LU = ("superlu", dict(check_floppy=False, tol=np.inf, max_refine=0))


class _Factor:
    """Tangent factorizations of the continuation: the configured (Cholesky)
    solver, symmetric-mode LU where the tangent is indefinite; counted."""

    def __init__(self, frame, opts):
        self.frame = frame
        self.solver = (opts.solver, {}) if isinstance(opts.solver, str) else opts.solver
        if opts.on_indefinite == "track":
            self.solver = (self.solver[0], dict(self.solver[1], **TRACK_SOLVES))
        self.count = 0

    def factor(self, st):
        """``(solve(b) -> x, indefinite)``: the interface of Newton's tangent."""
        solve, indefinite = self(st)
        return (lambda b: solve(b)[0]), indefinite

    def __call__(self, st):
        """``(solve(B) -> (X, SolveInfo), indefinite)`` at the state ``st``."""
        K = regularised(self.frame, self.frame.tangent(st))
        self.count += 1
        try:
            return make_solver(K, self.solver).solve, False
        except (FloppyNetworkError, IllConditionedError):
            pass
        try:
            return make_solver(K, _LU).solve, True
        except FloppyNetworkError as exc:
            raise NewtonFailed(f"tangent cannot be factored even by LU: {exc}", singular=True) from None


def _constraint_root(Dx, dxR, dxq, dl, mask):
    """Load increment ``dlam`` of a corrector: the root of ``||Dx + dxR + dlam dxq||_T = dl``
    closest in direction to ``Dx``.  Raises ``NewtonFailed`` for complex roots."""
    u, w = (Dx + dxR)[mask], dxq[mask]
    a, b, c = w @ w, 2.0 * (w @ u), u @ u - dl * dl
    disc = b * b - 4.0 * a * c
    if not a > 0 or disc < 0:
        raise NewtonFailed("arc-length constraint has no real root (step too long)")
    roots = (-b + np.array([1.0, -1.0]) * np.sqrt(disc)) / (2.0 * a)
    d = Dx[mask]
    return float(roots[np.argmax([(u + r * w) @ d for r in roots])])


def _arc_step(frame, x, lam, dl, sign_ref, opts, factor, mask):
    """One converged arc-length step of length ``dl`` from ``(x, lam)``.

    ``sign_ref``: the previous step's increment (orients the predictor).
    Returns ``(x, lam, increment Dx, state, stats)``; raises ``NewtonFailed``.
    """
    _, st = frame.residual(x, lam)
    solve, indefinite = factor(st)
    dxq = solve(frame.load_rate(st))[0]
    norm_q = np.linalg.norm(dxq[mask])
    if not norm_q > 0:
        raise NewtonFailed("load does not move the translations: no arc-length")
    sgn = 1.0 if sign_ref is None or sign_ref[mask] @ dxq[mask] >= 0 else -1.0
    dlam = sgn * dl / norm_q
    Dx, Dlam = dlam * dxq, dlam
    n_indef = int(indefinite)
    for it in range(1, opts.max_iter + 1):
        xi, li = x + Dx, lam + Dlam
        try:
            R, st = frame.residual(xi, li)
        except FemnetError as exc:
            raise NewtonFailed(str(exc)) from None
        rel, e_scale = residual_norms(frame, R, st, li, xi)
        if not np.isfinite(rel):
            raise NewtonFailed("residual not finite")
        solve, indefinite = factor(st)
        n_indef += indefinite
        X = solve(np.column_stack([-R, frame.load_rate(st)]))[0]
        dlam = _constraint_root(Dx, X[:, 0], X[:, 1], dl, mask)
        dx = X[:, 0] + dlam * X[:, 1]
        de = abs(float(R @ dx))
        Dx, Dlam = Dx + dx, Dlam + dlam
        if rel <= opts.tol_force and de <= opts.tol_energy * max(e_scale, 1e-300):
            xi, li = x + Dx, lam + Dlam
            R, st = frame.residual(xi, li)
            rel, e_scale = residual_norms(frame, R, st, li, xi)
            return xi, li, Dx, st, dict(iterations=it, residual=rel, at_floor=False, shifted=n_indef,
                                        energy_increment=de / max(e_scale, 1e-300),
                                        floor=relative_floor(frame, xi, st, li))
    raise NewtonFailed(f"arc-length corrector did not converge in {opts.max_iter} iterations "
                        f"(relative residual {rel:.1e})")


def arc_length_path(frame, lam_end, dlam0, options, x0=None, callback=None, tracker=None):
    """Follow the equilibrium path from ``(x0, 0)`` by arc-length steps until the
    load factor first reaches ``lam_end``; the first step is as long as the load
    increment ``dlam0`` makes it.

    Returns a :class:`~femnet.nonlinear.newton.PathResult` with one entry per
    arc-length step (``path_load`` may decrease), the last at ``lam_end``
    exactly.  ``callback(k, x, lam, state, factor)`` as in :func:`~femnet.nonlinear.path.solve_path`.
    Raises :class:`~femnet.errors.FemnetError` when a step fails ``max_cuts``
    halvings in a row or ``max_arc_steps`` steps do not reach ``lam_end``.
    """
    opts = options
    mask = translation_mask(frame)
    factor = _Factor(frame, opts)
    x = np.zeros(frame.n_dof) if x0 is None else np.array(x0, dtype=float)
    lam = 0.0
    _, st = frame.residual(x, lam)
    dxq = factor(st)[0](frame.load_rate(st))[0]
    dl = dl_first = abs(dlam0) * np.linalg.norm(dxq[mask])
    rec = {k: [] for k in PATH_KEYS}
    prev, cuts = None, 0
    for k in range(opts.max_arc_steps):
        try:
            xn, ln, Dx, stn, info = _arc_step(frame, x, lam, dl, prev, opts, factor, mask)
        except NewtonFailed as exc:
            if cuts >= opts.max_cuts:
                raise FemnetError(f"arc-length step {k + 1} from load factor {lam:.6g} failed "
                                  f"after {cuts} halvings: {exc}") from None
            cuts, dl = cuts + 1, 0.5 * dl
            continue
        direction = Dx
        if ln >= lam_end:                       # land on lam_end exactly (load control)
            t = (lam_end - lam) / (ln - lam)
            its = info["iterations"]
            try:
                xn, stn, info = newton(frame, x + t * (xn - x), lam_end, opts, factor)
                info["iterations"] += its
            except NewtonFailed as exc:
                if cuts >= opts.max_cuts:       # a shorter last step lands closer
                    raise FemnetError(f"arc-length path reached load factor {lam_end:.6g} but the "
                                      f"load-controlled solve there failed: {exc}") from None
                cuts, dl = cuts + 1, 0.5 * dl
                continue
            ln = lam_end
            if tracker is not None:             # the last stretch is monotone in the load factor
                act = tracker.check(len(rec["path_load"]), frame, xn, ln, stn, (x, lam, st), opts, factor)
                if act is not None and act[0] == "state":
                    xn, stn = act[1], act[2]
            Dx = direction = xn - x
        elif tracker is not None:
            def step(t, x=x, lam=lam, dl=dl, prev=prev):
                y, l, _, s_t, _ = _arc_step(frame, x, lam, t * dl, prev, opts, factor, mask)
                return y, l, s_t
            act = tracker.check_arc(len(rec["path_load"]), frame, xn, ln, stn, (x, lam), step, opts, factor)
            if act is not None and act[0] == "cut":
                if cuts >= opts.max_cuts:
                    raise FemnetError(f"arc-length step {k + 1} from load factor {lam:.6g} lands on "
                                      f"another branch after {cuts} halvings")
                cuts, dl = cuts + 1, 0.5 * dl
                continue
            if act is not None:                 # the stable branch: the next predictor along it,
                _, xn, ln, stn, direction = act  # the steps on the scale of the switch
                Dx = xn - x
                dl = float(np.linalg.norm(direction[mask]))
        x, lam, st, prev, cuts = xn, ln, stn, direction, 0
        record_step(rec, frame, x, lam, st, dict(info, **stability_info(tracker, opts)), 1)
        if callback is not None:
            callback(len(rec["path_load"]) - 1, x, lam, st, factor)
        if lam >= lam_end:
            return PathResult(x, lam, st, opts, path_arrays(rec), factor.count,
                              check_seconds=tracker.seconds if tracker is not None else 0.0,
                              events=tracker.events if tracker is not None else [])
        # steps at most 4x the first or a quarter of the displacement so far (a path that
        # leaves its first scale, as a buckled branch does, takes steps on its own)
        dl = min(dl * float(np.clip(np.sqrt(opts.arc_iterations / info["iterations"]), 0.5, 2.0)),
                 max(4.0 * dl_first, 0.25 * float(np.linalg.norm(x[mask]))))
    raise FemnetError(f"arc-length path did not reach load factor {lam_end:.6g} in "
                      f"{opts.max_arc_steps} steps (last load factor {lam:.6g})")

