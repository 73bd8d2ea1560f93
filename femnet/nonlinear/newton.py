r"""Newton-Raphson with line search and adaptive load stepping for a :class:`Frame`.

The equilibrium at load factor ``lam`` solves ``R(x, lam) = f_int(x, lam) -
lam f = 0``, the gradient of the potential ``Pi = W_int - lam f.x``.  Each
iteration factors the consistent tangent ``K_t`` through the solver path of
:func:`femnet.solvers.make_solver` (CHOLMOD with its residual and floppy
checks) and solves ``K_t dx = -R``.  :func:`femnet.nonlinear.path.solve_path`
follows a path by load control (:func:`newton_path`, here) or by arc length
(:mod:`femnet.nonlinear.arclength`, which uses this module's corrector).

Convergence (both, stated in the output):

* relative residual force ``||R|| / ||F|| <= tol_force``, ``F`` (per dof) the sum
  of the magnitudes of all element forces and dead loads entering the dof;
* energy increment ``|R . dx| <= tol_energy (W_int + |lam f.x|)``.

Rounding floor (``accept_floor``, default on, stated in the output): the
residual of an exact equilibrium cannot drop below the rounding of its
element forces, which with large rigid motions lies far above ``eps``
(:meth:`~femnet.nonlinear.corotational.Frame.residual_floor`: ``eps`` times
the magnitudes of the end values every local deformation is a difference of,
through the local stiffnesses, summed per dof).  An iterate whose relative
residual exceeds ``tol_force`` is accepted only when (i) the residual is at
or below that floor, ``||R|| <= ||R_floor||``, (ii) the energy increment
criterion holds, and (iii) a fresh, unshifted Newton step does not lower
``||R||`` (no further descent).  Such substeps are counted
(``path_at_floor``) and the floor is reported (``path_residual_floor``,
relative like ``path_residual``) for every step.

Line search: along ``dx`` the directional derivative ``g(s) = R(x + s dx).dx``
(the slope of ``Pi``) is driven towards zero by safeguarded secant steps
until ``|g(s)| <= 0.5 |g(0)|`` (Crisfield's criterion).  The full step is
taken as it is when it still descends or reduces ``||R||``: a pure energy
line search cuts the first steps of a slender beam to a crawl (the linear
step's spurious chord stretching costs much energy, measured: no
convergence in 12 iterations for the elastica where the full steps take 7).

Load stepping: target load factors ``lam_1 < lam_2 < ...``; between them
substeps are cut in half when Newton fails (up to ``max_cuts`` times) and
grown back after easy steps; the predictor extrapolates the last two
converged states (secant).  (Measured and dropped, docs/performance.md: a
tangent predictor from the stability check's factor at the converged state,
the path's rate ``dx/dlam``, whose soft modes carried the guess into other
minima, the curves 0.3-2.6 % off the small-step path that the secant's
follow to 1e-4; and that factor for the next step's first modified-Newton
iteration, no faster and again other minima.)

Singular or indefinite tangents.  A tangent that CHOLMOD cannot factor (or
whose floppy probe fires) marks a limit point, a bifurcation or a mechanism.
With ``on_indefinite="raise"`` (default) the step is cut until the failing
load factor is bracketed to ``max_cuts`` halvings, then
:class:`~femnet.errors.FloppyNetworkError` reports the bracket (attributes
``load_factor`` = last converged and ``load_factor_failed``).  Newton can
also converge *across* a limit point to a remote stable branch (the
shallow-truss snap-through does so from every load step tried): in ``raise``
mode each converged step must therefore conserve energy along the path (the
stored-energy change equals the trapezoid-rule work of the loads and imposed
displacements to a quarter of it, :func:`_check_same_branch`); a jump
releases energy no path carries and is cut like a singular tangent.
Arc-length continuation (``arc_length=True``,
:mod:`femnet.nonlinear.arclength`) follows the path through the limit point
instead.  With ``on_indefinite="shift"`` (quasi-static energy minimisation, used for
networks whose filaments buckle under shear) a tangent that does not factor
is replaced by the *clipped* tangent (negative geometric terms of compressed
chords and destabilising end moments dropped: positive semi-definite), the
full tangent being retried every third iteration; if even that fails,
``K_t + sigma diag(K_mat)`` with the smallest ``sigma`` of the ladder
:data:`SHIFTS` that factors (Levenberg-Marquardt).  Every factorization adds
``1e-12 diag(K_mat)``, the regularisation of the exact zero modes of rigid
sub-clusters hinged at one crosslink (as in the linear bulk solve).  Each step
is first shortened so that no element turns by more than :data:`MAX_TURN`
against its chord (a longer step can fold a segment past the branch cut of
its local rotations, where the energy jumps: measured with the former
separate wrap at ``|t| = pi``, L/l_c = 29.1, box 3, gamma 0.04 -> 0.06
stalled at residual 3e-3 without it; the cut is now at ``|t_a + t_b| / 2 =
pi``, :meth:`~femnet.nonlinear.corotational.Frame.state`), and
must lower the potential (Armijo backtracking, :func:`_armijo`; a step of the
clipped or shifted tangent along which the potential falls faster than its
quadratic model is lengthened, :data:`MAX_EXPAND`); a direction
that cannot moves one rung up the ladder for the same iterate, and the
iteration budget is 4 ``max_iter``, extended while the potential still falls
(:data:`MAX_EXTEND`: crossing a fold to another minimum, a buckled segment
snapping over).  Iterations without the full tangent are
counted (``path_shifted``); the converged state is an equilibrium to the same
tolerances, and a minimum: its full tangent must factor (:meth:`Tangent.stable`,
one factorization per converged substep), else Newton steps off the saddle along
the lowest eigenvector (:func:`_off_saddle`) and minimises on, up to
:data:`MAX_ESCAPES` times per step (a state still a saddle then fails the
step like a singular tangent: the step is cut and the failing load bracketed).  (Measured, L/l_c = 29.1, box 2.2, first step to gamma = 0.02: 22
iterations with the clipped tangent; with the shift ladder alone Newton sat at
``sigma = 1e-3`` gaining 0.5 % per iteration.)

Modified Newton (``modified=True``): the factorization of a substep's first
iteration is reused while the residual drops by at least ``reuse_ratio`` per
iteration, refactored otherwise.
"""

import time
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from femnet.errors import FemnetError, FloppyNetworkError, IllConditionedError
from femnet.nonlinear.corotational3d import end_layout, frame_dim, regularised
from femnet.solvers.base import make_solver
from femnet.solvers.direct import pattern_factor

#: largest change of a chord-relative end rotation per step in ``shift`` mode (rad)
MAX_TURN = 0.3
#: Levenberg-Marquardt shifts (relative to the material diagonal) tried in turn
SHIFTS = (1e-12, 1e-8, 1e-5, 1e-3, 1e-1, 1.0, 10.0)


@dataclass
class NewtonOptions:
    """Tolerances and strategy of :func:`~femnet.nonlinear.path.solve_path`."""

    tol_force: float = 1e-8
    tol_energy: float = 1e-12
    max_iter: int = 30            #: per substep; ``shift`` mode (minimisation) allows 4x
    line_search: bool = True
    modified: bool = False
    reuse_ratio: float = 0.3
    max_cuts: int = 10
    accept_floor: bool = True     #: accept a stalled residual at its rounding floor (module text)
    arc_length: bool = False      #: arc-length continuation (:mod:`femnet.nonlinear.arclength`)
    arc_iterations: int = 5       #: desired corrector iterations per arc-length step
    max_arc_steps: int = 500      #: arc-length steps allowed to reach the last load factor
    #: ``track``: an indefinite tangent is factored by LU and the stability of every
    #: converged target is tracked (:mod:`femnet.nonlinear.stability`); ``raise``: it stops
    #: the step; ``shift``: minimisation (module text)
    on_indefinite: str = "track"
    #: at a bifurcation (``track``): ``stable`` switches to the stable branch, ``primary``
    #: keeps the primary one (its points beyond counted unstable)
    branch: str = "stable"
    solver: tuple = ("cholmod", {})

    def __post_init__(self):
        if self.on_indefinite not in ("raise", "shift", "track"):
            raise FemnetError(f"on_indefinite must be track, raise or shift (got {self.on_indefinite!r})")
        if self.branch not in ("stable", "primary"):
            raise FemnetError(f"branch must be stable or primary (got {self.branch!r})")


@dataclass
class PathResult:
    """Converged states at the target load factors.

    ``x`` (n_dof,) and ``state`` at the last target; per target ``path_load``,
    ``path_energy`` (stored energy ``W_int``), ``path_potential`` (``W_int -
    lam f.x``), ``path_iterations`` (Newton iterations, substeps included),
    ``path_substeps``, ``path_residual`` (final relative residual force),
    ``path_energy_increment`` (final relative energy increment),
    ``path_residual_floor`` (relative rounding floor of the residual at the
    final state), ``path_at_floor`` (substeps accepted at the floor rather than
    at ``tol_force``) and ``path_shifted`` (iterations with a shifted tangent).
    """

    x: np.ndarray
    lam: float
    state: object
    options: NewtonOptions
    path: dict = field(default_factory=dict)
    factorizations: int = 0
    frame: object = None          #: the frame ``x`` belongs to (changed by ``adapt``)
    check_seconds: float = 0.0    #: wall time of the stability checks (minimisation, tracking)
    events: list = field(default_factory=list)   #: critical points (:class:`~femnet.nonlinear.tracking.Event`)

    @property
    def stable(self):
        """Whether the last point is stable (True where not tracked)."""
        return int(self.path["path_negative"][-1]) <= 0

    def summary(self):
        p = self.path
        n_floor = int(np.sum(p["path_at_floor"]))
        floor = (f" or, in {n_floor} substeps, at its rounding floor (estimated per dof from eps "
                 f"times the end-value magnitudes; max floor {np.max(p['path_residual_floor']):.1e})"
                 if n_floor else "")
        kind = ("arc-length (cylindrical) steps, load factor between "
                f"{np.min(p['path_load']):.6g} and {np.max(p['path_load']):.6g}"
                if self.options.arc_length else "steps")
        odd = "indefinite" if self.options.on_indefinite == "track" else "shifted"
        text = (f"{len(p['path_load'])} {kind}, {int(np.sum(p['path_iterations']))} Newton iterations "
                f"({int(np.sum(p['path_substeps']))} substeps, {self.factorizations} factorizations, "
                f"{int(np.sum(p['path_shifted']))} {odd}); converged on relative residual force "
                f"<= {self.options.tol_force:.0e}{floor} (max {np.max(p['path_residual']):.1e}) and "
                f"relative energy increment <= {self.options.tol_energy:.0e}")
        if self.options.on_indefinite == "track":
            neg = p["path_negative"]
            text += ("; stability tracked: every point stable" if not np.any(neg > 0) else
                     f"; stability tracked: {int(np.sum(neg > 0))} of {len(neg)} points unstable, "
                     + ("the last stable" if neg[-1] == 0 else
                        f"the LAST UNSTABLE ({int(neg[-1])} negative eigenvalues of the tangent)"))
        for ev in self.events:
            text += f"; {ev.text()}"
        return text


class NewtonFailed(Exception):
    """A Newton (or arc-length) corrector that did not converge: the step is cut.

    ``singular``: it failed at a singular or indefinite tangent (or a jump to a
    remote branch), reported as :class:`~femnet.errors.FloppyNetworkError` when
    the cuts run out; otherwise as :class:`~femnet.errors.FemnetError`.
    """

    def __init__(self, msg, singular=False):
        super().__init__(msg)
        self.singular = singular


class Tangent:
    """Factorizations of the tangent (shifted where asked), counted.

    The tangents of one frame share their sparsity pattern, so every
    CHOLMOD factorization after the first reuses the first's analysis (order
    and supernodes: :meth:`femnet.solvers.cholmod.Factor.refactor`, a third of
    a factorization saved at 14k dofs).  The factorizations of the
    minimisation (``shift`` mode: full, clipped and shifted tangents, without
    the solver's checks) go further: the compressed columns are laid out once
    per frame and each tangent's values, the diagonal shift included, are
    summed straight into them (:class:`femnet.solvers.direct.PatternFactor`;
    measured, docs/performance.md), where femnet's CHOLMOD binding serves;
    otherwise through :func:`~femnet.solvers.base.make_solver` with the shift
    added to an assembled matrix."""

    def __init__(self, frame, opts):
        self.frame, self.opts = frame, opts
        self.count = 0
        self.check_seconds = 0.0  # spent in :meth:`stable` (the minimisation's stability check)
        self.start = 0            # 0: full / clipped tangent; i > 0: rung of SHIFTS to try first
        self.full_ok, self.since_full = True, 0
        self.last = None          # the latest direct solver: its analysis serves the next
        self.pattern = None       # PatternFactor of the frame's tangents (False: not available)
        self.minimum = None       # (tangent, solve) of the state :meth:`stable` found a minimum
        #                           (valid until the next factorization overwrites the factor)

    def _solver(self, M, name, opts):
        self.count += 1
        self.minimum = None       # a new factor overwrites the earlier one (reused analysis)
        if name in DIRECT:
            opts = dict(opts, reuse=self.last, refactorable=True)
        s = make_solver(M, (name, opts))
        self.last = s if name in DIRECT else None
        return lambda b: s.solve(b)[0]

    def _plain(self, K, shift):
        """``b -> (K + diag(shift))^{-1} b`` for the element system ``K``, factored
        without the solver's checks (:class:`~femnet.errors.FloppyNetworkError`
        where it is not positive definite)."""
        name = self.opts.solver if isinstance(self.opts.solver, str) else self.opts.solver[0]
        name = name if name in DIRECT else "cholmod"
        if self.pattern is None:
            self.pattern = (name == "cholmod" and pattern_factor(K)) or False
        if not self.pattern:
            return self._solver(_shifted(K.csr(), shift), name,
                                dict(check_floppy=False, tol=np.inf, max_refine=0))
        self.count += 1
        self.minimum = None
        return self.pattern.solver(K, shift)

    def clipped_solver(self, st, diag):
        """``b -> K_clipped^{-1} b`` at ``st`` (positive semi-definite, regularised)."""
        Kp = _shifted(self.frame.tangent(st, clip=True).csr(), SHIFTS[0] * diag)
        for sigma in SHIFTS:
            try:
                s = make_solver(_shifted(Kp.copy(), sigma * diag), ("cholmod", dict(
                    check_floppy=False, tol=np.inf, max_refine=0)))
                return lambda b: s.solve(b)[0]
            except FloppyNetworkError:
                continue
        return lambda b: b / diag

    def stable(self, st):
        """Whether the full tangent at ``st`` (with the ``SHIFTS[0]`` regularisation of
        every factorization) is positive definite: a minimum, not a saddle."""
        t0 = time.perf_counter()
        K = self.frame.tangent(st)
        try:
            solve = self._plain(K, SHIFTS[0] * self.frame.material_diagonal(K))
        except FloppyNetworkError:
            return False
        finally:
            self.check_seconds += time.perf_counter() - t0
        self.minimum = (K, solve)     # serves the shear modulus solve at this state
        return True

    def factor(self, st):
        """``(solve(b) -> x, shifted)``; ``shifted`` when ``sigma > SHIFTS[0]``."""
        K = self.frame.tangent(st)
        name, o = (self.opts.solver, {}) if isinstance(self.opts.solver, str) else self.opts.solver
        if self.opts.on_indefinite in ("raise", "track"):
            K = regularised(self.frame, K)
            if self.opts.on_indefinite == "track":      # near a critical point: no floppy probe
                o = dict(o, **TRACK_SOLVES)
            try:
                return self._solver(K, name, o), False
            except (FloppyNetworkError, IllConditionedError) as exc:
                if self.opts.on_indefinite == "raise":
                    raise NewtonFailed(str(exc), singular=True) from None
            try:                                    # an unstable state: symmetric-mode LU
                self.count += 1
                self.minimum = None
                s = make_solver(K, ("superlu", dict(check_floppy=False, tol=np.inf, max_refine=0)))
                return (lambda b: s.solve(b)[0]), True
            except FloppyNetworkError as exc:
                raise NewtonFailed(f"tangent cannot be factored even by LU: {exc}", singular=True) from None
        diag = self.frame.material_diagonal(K)
        if self.start == 0:
            # the clipped tangent, below, is the full one with its negative weights dropped
            if self.full_ok or self.since_full >= 3:
                self.since_full = 0
                try:
                    solve = self._plain(K, SHIFTS[0] * diag)
                    self.full_ok = True
                    return solve, False
                except FloppyNetworkError:
                    self.full_ok = False
            self.since_full += 1
            try:
                return self._plain(replace(K, k=np.maximum(K.k, 0.0)), SHIFTS[0] * diag), True
            except FloppyNetworkError:
                self.start = 1
        for i in range(min(self.start, len(SHIFTS) - 1), len(SHIFTS)):
            try:
                solve = self._plain(K, SHIFTS[i] * diag)
            except FloppyNetworkError:
                continue
            self.start = i
            return solve, True
        raise NewtonFailed("tangent not positive definite even with the largest shift", singular=True)


#: steps off a saddle allowed per load step in ``shift`` mode (:func:`newton`); a
#: state still a saddle after them fails the step (singular: the step is cut, and
#: the bifurcation bracketed)
MAX_ESCAPES = 5
#: ``shift`` mode: the iteration budget (4 ``max_iter``) grows by ``max_iter`` at a time,
#: up to this factor, while over the last ``max_iter`` iterations the potential fell by
#: more than :data:`PROGRESS` of its scale or the residual by 10x: Newton is still
#: converging, or crossing to another minimum (a
#: buckled segment snapping to its other side takes a finite rotation in linearised
#: steps: measured, L/l_c = 20, lambda/L = 0.412, box 2.2, seed 1, 2 elements per
#: segment, gamma = 0.1008: 149 iterations, end rotations changing sign, the potential
#: 6e-6 lower; every retry with 120 iterations failed, and halving the step cannot
#: move a fold)
MAX_EXTEND = 4
PROGRESS = 1e-10


def _off_saddle(frame, tangent, x, st, lam):
    """``x`` moved off the saddle ``st`` along the tangent's most negative curvature.

    The direction is the lowest eigenvector of the tangent (LOBPCG, preconditioned
    by the factor of the clipped tangent, a deterministic start); the step along
    it (either sign) is the one of lowest potential among largest translations of
    1e-3 .. 0.3 times the element the mode moves most (a buckling mode grows to
    that size), so the minimisation goes on downhill instead of back to the
    saddle.  (Measured, L/l_c = 10, box 2.2, seed 1, gamma = 0.242: steps scaled
    by the frame's shortest element, 8e-4 L where the buckling segment's elements
    are 0.14 L, lowered the potential by 2e-11 of it and Newton crawled back
    towards the saddle, five times.)"""
    from scipy.sparse.linalg import LinearOperator, lobpcg
    Kt = frame.tangent(st)
    K, diag = Kt.csr(), frame.material_diagonal(Kt)
    pre = tangent.clipped_solver(st, diag)
    n = K.shape[0]
    M = LinearOperator((n, n), matvec=lambda v: pre(np.asarray(v).reshape(-1)), dtype=float)
    X = np.random.default_rng(0).standard_normal((n, 2))
    # a rough direction serves (the step below is chosen by the potential): lobpcg's
    # warning that it did not reach its tolerance is no news to the user
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        vals, vecs = lobpcg(K, X, M=M, largest=False, maxiter=60, tol=1e-6)
    v = vecs[:, int(np.argmin(vals))]
    dd = np.where(frame.edofs >= 0, v[np.maximum(frame.edofs, 0)], 0.0)[:, end_layout(frame_dim(frame))[0]]
    amp = np.abs(dd).max(axis=1)
    e = int(np.argmax(amp))                  # the element the mode translates most
    if amp[e] > 0:
        v = v * (float(frame.l0[e]) / float(amp[e]))
    else:                                    # a mode of rotations only
        v = v * (float(frame.l0.min()) / max(float(np.abs(v).max()), 1e-300))
    best, E0 = x, frame.energy(x, lam)[0]
    for s in (1e-3, 1e-2, 0.1, 0.3):
        for sign in (1.0, -1.0):
            y = x + sign * s * v
            try:
                E = frame.energy(y, lam)[0]
            except FemnetError:
                continue
            if E < E0:
                best, E0 = y, E
    return best


#: longest step (in Newton steps of the clipped or shifted tangent) :func:`_armijo` tries
#: where the potential falls along it faster than its quadratic model says
#: (:data:`EXPAND_SLOPE`): near a saddle the clipped tangent, blind to the negative
#: curvature, crawls (measured, L/l_c = 15, lambda/L = 0.191, box 2.5, auto, gamma
#: 0.106 -> 0.179: 108 of 119 iterations clipped, the potential falling by 1.1x more
#: each, before the full tangent factored again)
MAX_EXPAND = 16.0
EXPAND_SLOPE = 0.75

#: solver options of the Newton steps where stability is tracked: a near-singular tangent
#: (a critical point) is no error there, and Newton corrects what one solve leaves
TRACK_SOLVES = dict(check_floppy=False, tol=np.inf, max_refine=0)
#: solvers that factor (and can reuse an analysis); others (AMG) build afresh
DIRECT = ("cholmod", "cholespy", "superlu")


def _shifted(M, shift):
    """CSR ``M`` with ``shift`` (n,) added to its diagonal, in place and without
    changing the pattern (a sum with ``sp.diags`` drops exact zeros)."""
    M.setdiag(M.diagonal() + shift)
    return M


def residual_norms(frame, R, st, lam, x):
    """``(relative residual ||R|| / ||F||, energy scale W_int + |lam f.x|)`` of the
    residual ``R`` at ``(x, lam)`` (state ``st``): the two convergence measures
    of the module text (``||R|| / ||F||`` is 0 where ``F`` vanishes)."""
    scale = np.linalg.norm(frame.force_scale(st, lam))
    rel = np.linalg.norm(R) / scale if scale > 0 else 0.0
    s, b, k = frame.energies(st, x)
    e_scale = float(s.sum() + b.sum() + k.sum()) + abs(lam * float(frame.f @ x))
    return rel, e_scale


def relative_floor(frame, x, st, lam):
    """Relative rounding floor ``||R_floor|| / ||F||`` of the residual at ``(x, lam)``."""
    scale = np.linalg.norm(frame.force_scale(st, lam))
    return np.linalg.norm(frame.residual_floor(x, st, lam)) / scale if scale > 0 else 0.0


def _no_descent(frame, x, R, lam, dx):
    """Whether the (fresh, unshifted) Newton step ``dx`` fails to lower ``||R||``:
    no further descent from ``x``."""
    try:
        R1, _ = frame.residual(x + dx, lam)
    except FemnetError:
        return True
    return bool(np.linalg.norm(R1) >= np.linalg.norm(R))


def newton(frame, x, lam, opts, tangent):
    """Equilibrium at ``lam`` from the guess ``x``.  Returns ``(x, state, stats)``."""
    x = np.array(x, dtype=float)
    try:
        R, st = frame.residual(x, lam)
    except FemnetError as exc:
        raise NewtonFailed(str(exc)) from None
    if frame.n_dof == 0:            # every dof imposed: the state is the load's
        return x, st, dict(iterations=0, residual=0.0, at_floor=False, energy_increment=0.0, shifted=0,
                           floor=0.0, escapes=0)
    solve, shifted, n_shift = None, False, 0
    r_prev = None
    escapes = 0
    minimise = opts.on_indefinite == "shift"
    max_iter = opts.max_iter * (4 if minimise else 1)
    cap = max_iter * (MAX_EXTEND if minimise else 1)
    it, mark, e_scale = 0, None, 0.0
    while True:
        if it == max_iter:
            # minimisation: more iterations while the potential still falls (a snap
            # to another minimum) or the residual does (:data:`MAX_EXTEND`), else give up
            if not (max_iter < cap and mark is not None
                    and (frame.energy(x, lam, st)[0] < mark[0] - PROGRESS * e_scale
                         or residual_norms(frame, R, st, lam, x)[0] < 0.1 * mark[1])):
                break
            max_iter += opts.max_iter
        it += 1
        rel, e_scale = residual_norms(frame, R, st, lam, x)
        if minimise and it == max_iter - opts.max_iter + 1:
            mark = (frame.energy(x, lam, st)[0], rel)
        if not np.isfinite(rel):
            raise NewtonFailed("residual not finite")
        reuse = opts.modified and solve is not None and r_prev is not None \
            and rel <= opts.reuse_ratio * r_prev
        if not reuse:
            solve, shifted = tangent.factor(st)
        n_shift += shifted
        dx = solve(-R)
        g0 = float(R @ dx)
        if g0 > 0 and reuse:                        # stale factor: not a descent direction
            solve, shifted = tangent.factor(st)
            n_shift += shifted
            dx = solve(-R)
            g0 = float(R @ dx)
        de = abs(g0)
        energy_ok = de <= opts.tol_energy * max(e_scale, 1e-300)
        if rel <= opts.tol_force and energy_ok:
            xn = x + dx
            Rn, stn = frame.residual(xn, lam)
            if minimise and not tangent.stable(stn):
                # a saddle (a straight segment past its Euler load, say): minimisation
                # must not stop there; step off it along the most negative curvature
                if escapes >= MAX_ESCAPES:
                    raise NewtonFailed(f"converged to a saddle (tangent not positive definite) "
                                        f"again after {MAX_ESCAPES} steps off it", singular=True)
                escapes += 1
                x = _off_saddle(frame, tangent, xn, stn, lam)
                R, st = frame.residual(x, lam)
                solve = r_prev = None
                continue
            rel_final, e_scale = residual_norms(frame, Rn, stn, lam, xn)
            return xn, stn, dict(iterations=it, residual=max(rel_final, 0.0), at_floor=False,
                                 energy_increment=de / max(e_scale, 1e-300), shifted=n_shift,
                                 floor=relative_floor(frame, xn, stn, lam), escapes=escapes)
        if energy_ok and opts.accept_floor and opts.tol_force < rel <= relative_floor(frame, x, st, lam):
            if reuse:                               # the floor test needs a fresh Newton step
                solve, shifted = tangent.factor(st)
                n_shift += shifted
                dx = solve(-R)
                g0 = float(R @ dx)
            if not shifted and _no_descent(frame, x, R, lam, dx):
                return x, st, dict(iterations=it, residual=rel, at_floor=True, shifted=n_shift,
                                   energy_increment=abs(g0) / max(e_scale, 1e-300),
                                   floor=relative_floor(frame, x, st, lam))
        r_prev = rel
        try:
            if opts.on_indefinite == "shift":
                # no element may turn by more than MAX_TURN against its chord in one
                # step: a large step can fold a segment past the branch cut of its
                # local rotations, where the energy jumps
                turn = frame.max_local_rotation(st, dx)
                if turn > MAX_TURN:
                    dx, g0 = dx * (MAX_TURN / turn), g0 * (MAX_TURN / turn)
                # a step of the clipped or shifted tangent may be lengthened (up to
                # the turn limit): it misses the negative curvature it is crossing
                s_max = min(MAX_EXPAND, MAX_TURN / max(turn, 1e-300)) if shifted else 1.0
                s, R1, st1 = _armijo(frame, x, dx, lam, g0, st, e_scale, s_max=s_max)
                if s == 0.0:                        # no energy decrease: larger shift, same x
                    tangent.start += 1
                    solve = None
                    continue
                if s >= 1.0:
                    tangent.start = max(tangent.start - 1, 0)
            else:
                R1, st1 = frame.residual(x + dx, lam)
                s = 1.0
                if opts.line_search:
                    s, R1, st1 = _line_search(frame, x, dx, lam, g0, R, R1, st1)
        except FemnetError as exc:
            raise NewtonFailed(str(exc)) from None
        x = x + s * dx
        R, st = R1, st1
        if rel > 1e6 and it > 3:
            break
    raise NewtonFailed(f"no convergence in {max_iter} iterations (relative residual {rel:.1e})")


def _armijo(frame, x, dx, lam, g0, st, e_scale, c1=1e-4, max_bt=5, s_max=1.0):
    """Energy-decreasing step length along a descent direction (backtracking with
    quadratic interpolation), for minimisation through unstable regions.

    Returns ``(s, R, state)``; ``s = 0`` when no step decreases the potential
    (the caller then raises the shift).  Decreases below the rounding of the
    potential (``1e-12`` of its scale) count as decreases.  Where the full step
    lowers the potential by more than :data:`EXPAND_SLOPE` of the linear
    prediction ``g0`` (a positive definite quadratic model lowers it by half:
    the direction crosses non-positive curvature the model does not have), the
    step is doubled while the potential keeps falling, up to ``s_max``.
    """
    E0, _ = frame.energy(x, lam, st)
    floor = 1e-12 * max(e_scale, 1e-300)
    if g0 >= 0:
        return 0.0, None, None
    s = 1.0
    for _ in range(max_bt):
        try:
            E1, st1 = frame.energy(x + s * dx, lam)
        except FemnetError:
            E1 = np.inf
        if E1 <= E0 + c1 * s * g0 + floor:
            if s == 1.0 and s_max > 1.0 and E1 - E0 < EXPAND_SLOPE * g0:
                t = 2.0
                while t <= s_max:
                    try:
                        Et, stt = frame.energy(x + t * dx, lam)
                    except FemnetError:
                        break
                    if not Et < E1:
                        break
                    s, E1, st1, t = t, Et, stt, 2.0 * t
            return s, frame.residual(x + s * dx, lam, st1)[0], st1
        if not np.isfinite(E1):
            s *= 0.25
            continue
        s = float(np.clip(-g0 * s * s / (2.0 * (E1 - E0 - g0 * s)), 0.1 * s, 0.5 * s))
    return 0.0, None, None


def _line_search(frame, x, dx, lam, g0, R0, R1, st1, eta=0.5, max_ls=8):
    """Step length ``s`` along ``dx`` with ``|g(s)| <= eta |g(0)|`` (safeguarded secant)."""
    g1 = float(R1 @ dx)
    if g0 >= 0 or g1 <= 0 or abs(g1) <= eta * abs(g0) or np.linalg.norm(R1) < np.linalg.norm(R0):
        return 1.0, R1, st1           # no descent information, still descending, or good enough
    lo, glo, hi, ghi = 0.0, g0, 1.0, g1
    s, R, st = 1.0, R1, st1
    for _ in range(max_ls):
        s = hi - ghi * (hi - lo) / (ghi - glo)
        s = float(np.clip(s, lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo)))
        R, st = frame.residual(x + s * dx, lam)
        g = float(R @ dx)
        if abs(g) <= eta * abs(g0):
            break
        if g < 0:
            lo, glo = s, g
        else:
            hi, ghi = s, g
    return s, R, st


def newton_path(frame, loads, opts, x0=None, callback=None, adapt=None, tracker=None):
    """Load control through the increasing load factors ``loads`` (checked by
    :func:`femnet.nonlinear.path.solve_path`, which documents the arguments and
    the result): Newton substeps, halved where they fail, grown back after easy
    ones (the module text); ``tracker`` (:class:`~femnet.nonlinear.tracking.Tracker`)
    checks the stability of every converged target after ``adapt``."""
    tangent = Tangent(frame, opts)
    x = np.zeros(frame.n_dof) if x0 is None else np.array(x0, dtype=float)
    lam, prev = 0.0, None
    rec = {k: [] for k in PATH_KEYS}
    st = None
    factorizations = 0
    k = its = jumps = 0       # jumps: targets redone because they landed on an unstable branch
    checks = 0.0
    correct = False               # re-converge the current target on a changed frame
    redo = False                  # that failing: the target again from its carried-over start
    while k < len(loads):
        target = loads[k]
        if not correct and hasattr(frame, "rewrap"):
            # (3D) a rotation vector far past pi by its shorter equivalent, the predictor's
            # previous state alike (the tangent of a rotation vector is singular at 2 pi)
            x_new, p_new = frame.rewrap(x, None if prev is None else prev[0])
            if x_new is not x:
                x, st = x_new, frame.state(x_new, lam)
                prev = None if prev is None else (p_new, prev[1])
        if not correct:           # (a re-convergence at the target keeps the target's start)
            start, start_prev = (x, lam, st), prev
        step = (target - lam) * 0.5 ** jumps
        subs = shifted = at_floor = 0
        cuts = 0
        while lam < target or correct:
            dl = min(step, target - lam)
            if target - lam - dl < 1e-12 * target:
                dl = target - lam
            guess = x if prev is None else x + (x - prev[0]) * dl / (lam - prev[1])
            try:
                xn, stn, info = newton(frame, guess, lam + dl, opts, tangent)
                if opts.on_indefinite in ("raise", "track") and not correct:
                    _check_same_branch(frame, x, st if st is not None else frame.state(x, lam),
                                       lam, xn, stn, lam + dl)
            except NewtonFailed as exc:
                if correct and redo:
                    # a large refinement at once: the target in substeps from its start instead
                    (x, lam, st), prev, correct, redo = start, None, False, False
                    step = 0.5 * (target - lam)
                    continue
                if cuts >= opts.max_cuts or correct:
                    if tracker is not None:
                        tracker.diagnose(frame, x, lam, st, lam + dl, k, exc)
                    _fail(exc, lam, lam + dl, k)
                cuts += 1
                step = 0.5 * dl
                continue
            if not correct:
                prev = (x, lam)
            # (after a re-convergence on a changed frame, prev stays the carried-over start
            # of the step: the next target's secant predictor)
            correct = False
            x, st, lam = xn, stn, (target if dl == target - lam else lam + dl)
            its += info["iterations"]
            subs += 1
            shifted += info["shifted"]
            at_floor += info["at_floor"]
            if info["iterations"] <= 4 and cuts:
                step, cuts = 2 * dl, max(cuts - 1, 0)
        changed = adapt(k, x, lam, st, start[0], start[1], tangent) if adapt is not None else None
        if changed is None and tracker is not None:
            act = tracker.check(k, frame, x, lam, st, start, opts, tangent, jumps < opts.max_cuts)
            if act is not None and act[0] == "cut":
                # the target was reached on another, unstable branch: again in shorter substeps
                jumps += 1
                (x, lam, st), prev = start, start_prev
                continue
            if act is not None and act[0] == "model":
                changed = act[1]
            elif act is not None:
                # the stable branch: re-converged (and its error estimated) at the target, the
                # predictor starting anew
                x, st, prev, correct = act[1], act[2], None, True
                continue
        if changed is not None:
            # the model changed: re-converge this target, or solve it again from its start
            factorizations += tangent.count
            checks += tangent.check_seconds
            frame, x, lam, before = changed
            x, st = np.asarray(x, dtype=float), None
            correct = lam == target
            redo = correct and before is not None and start[1] < lam
            if correct and before is not None:      # the target's start, carried over too
                start = (np.asarray(before, dtype=float), start[1], None)
            # the secant predictor goes on from the step's start
            prev = (start[0], start[1]) if correct and before is not None and start[1] < lam else None
            start_prev = None           # (in the old frame's dofs: a later cut starts without it)
            tangent = Tangent(frame, opts)
            continue
        redo = False
        record_step(rec, frame, x, lam, st, dict(info, iterations=its, shifted=shifted,
                                                 at_floor=at_floor, **stability_info(tracker, opts)), subs)
        its = jumps = 0
        if callback is not None:
            callback(k, x, lam, st, tangent)
        k += 1
    return PathResult(x, lam, st, opts, path_arrays(rec), factorizations + tangent.count, frame,
                      checks + tangent.check_seconds + (tracker.seconds if tracker is not None else 0.0),
                      tracker.events if tracker is not None else [])


def stability_info(tracker, opts):
    """``negative`` and ``lowest`` of a converged point for :func:`record_step`: the
    tracker's, or for the minimisation (a minimum by its check) 0 and NaN, else
    -1 (not known) and NaN."""
    if tracker is not None:
        return dict(negative=tracker.negative, lowest=tracker.lowest)
    return dict(negative=0 if opts.on_indefinite == "shift" else -1, lowest=np.nan)


#: per-step arrays of a :class:`PathResult` (those in ``PATH_COUNTS`` are integers);
#: ``path_negative`` the inertia of the tangent (-1: not tracked), ``path_lowest`` its
#: lowest scaled eigenvalue (:mod:`femnet.nonlinear.stability`; NaN: not computed)
PATH_KEYS = ("path_load", "path_energy", "path_potential", "path_iterations", "path_substeps",
             "path_residual", "path_energy_increment", "path_residual_floor", "path_at_floor",
             "path_shifted", "path_negative", "path_lowest")
PATH_COUNTS = ("path_iterations", "path_substeps", "path_at_floor", "path_shifted", "path_negative")


def record_step(rec, frame, x, lam, st, info, substeps):
    """Append one converged step to ``rec`` (lists by :data:`PATH_KEYS`); ``info``:
    ``iterations``, ``residual``, ``energy_increment``, ``floor``, ``at_floor``, ``shifted``."""
    energy, _ = frame.energy(x, lam, st)
    for key, val in (("path_load", lam), ("path_energy", energy + lam * float(frame.f @ x) - frame.follower_energy(st)),
                     ("path_potential", energy), ("path_iterations", info["iterations"]),
                     ("path_substeps", substeps), ("path_residual", info["residual"]),
                     ("path_energy_increment", info["energy_increment"]),
                     ("path_residual_floor", info["floor"]), ("path_at_floor", int(info["at_floor"])),
                     ("path_shifted", info["shifted"]), ("path_negative", info.get("negative", -1)),
                     ("path_lowest", info.get("lowest", np.nan))):
        rec[key].append(val)


def path_arrays(rec):
    """The recorded lists as arrays (counts as int64)."""
    return {k: np.asarray(v, dtype=np.int64 if k in PATH_COUNTS else float) for k, v in rec.items()}


def _load_power(frame, x, lam, st):
    """``dW/dlam`` along an equilibrium path at ``(x, lam)`` (``W = W_int + lam Phi``,
    ``Phi`` the follower forces'), less the part ``lam f . dx/dlam`` carried by the
    dead loads: :meth:`~femnet.nonlinear.corotational.Frame.load_power`."""
    return frame.load_power(st)


def _check_same_branch(frame, x, st, lam, xn, stn, lam_n):
    """Raise a singular ``NewtonFailed`` if a converged load step from ``(x, lam)``
    to ``(xn, lam_n)`` does not conserve energy along a continuous path.

    On an equilibrium path ``dW_int = lam f . dx + sum_e f_e . d0_e dlam``
    (Clapeyron), so the stored-energy change of a step equals that integral,
    here by the trapezoid rule (error third order in the step).  A step that
    jumped across an unstable branch to a remote one (a snap-through under load
    control: Newton converges across the limit point) releases energy that
    no path carries: its mismatch is of the order of the work itself.  A
    mismatch above a quarter of the work marks such a jump (a large smooth step
    may trip it too; it is then halved like any failed step).
    """
    W0 = frame.energy(x, lam, st)[0] + lam * float(frame.f @ x)
    W1 = frame.energy(xn, lam_n, stn)[0] + lam_n * float(frame.f @ xn)
    work = 0.5 * (lam + lam_n) * float(frame.f @ (xn - x)) \
        + 0.5 * (_load_power(frame, x, lam, st) + _load_power(frame, xn, lam_n, stn)) * (lam_n - lam)
    if abs((W1 - W0) - work) > 0.25 * (abs(W1 - W0) + abs(work)) + 1e-12 * (abs(W0) + abs(W1)):
        raise NewtonFailed(f"the step jumped to a remote branch (stored energy changed by "
                            f"{W1 - W0:.3g}, the path's work is {work:.3g})", singular=True)


def _fail(exc, lam, lam_failed, k):
    if exc.singular:
        err = FloppyNetworkError(
            f"tangent stiffness singular or indefinite between load factors {lam:.6g} and "
            f"{lam_failed:.6g} (step {k + 1}): a limit or bifurcation point, or a mechanism ({exc})")
    else:
        err = FemnetError(f"Newton did not converge between load factors {lam:.6g} and "
                          f"{lam_failed:.6g} (step {k + 1}) after halving the step: {exc}")
    err.load_factor, err.load_factor_failed = lam, lam_failed
    raise err from None
