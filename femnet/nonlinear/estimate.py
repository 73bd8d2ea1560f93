r"""A posteriori discretisation error of a subdivided frame: every segment once refined.

The corotational cubic of :mod:`femnet.nonlinear.corotational` is exact for a
straight, unloaded Euler-Bernoulli segment; what a segment's elements cannot carry
is the bending they would do with more elements: large rotations against the
chord, the boundary layers of a taut segment, the shape of a buckled one.  The
estimate asks the finer model directly.  At a converged state ``x`` of a
:class:`~femnet.nonlinear.segments.Subdivision`, every segment is split into twice
its elements (:func:`~femnet.nonlinear.segments.map_state` puts the new nodes on
the old elements' cubics) and its interior nodes are relaxed with the original
dofs (crosslinks, fibre nodes, supports) held (:func:`relax_interior`: one
minimisation whose tangent has one block per segment).  Per segment this gives

* ``eta`` the energy the finer elements release (``> 0``: the coarse segment is too stiff);
* ``df`` (m, 6) the change of the forces its ends exert on the held nodes.

The coarse state is an equilibrium, so ``dR = sum_e P_e^T df_e`` is the residual
of the finer model at ``x``, and one Newton step of it with the coarse tangent,
``dx = -K_t^{-1} dR``, predicts how far the solution moves under the refinement,
amplified where the tangent is soft (near buckling) as the true error is.  In
arc-length continuation the step is the bordered one (the point moves normal
to the path, ``dlam`` with it), which stays finite at limit points.  The
estimate of a quantity is its predicted change: translations and rotations
(largest change over the largest value), the load factor, the energy
(``sum eta / W``).  The segments to refine are those of the largest
``|eta| + |df . dx|`` (the second term weights each segment's force change by
the response it causes).  Tested against refinement (tests/test_estimate.py) and
calibrated in docs/nonlinear.md, "The error estimate".
"""

from dataclasses import dataclass

import numpy as np

from femnet.errors import FemnetError, FloppyNetworkError
from femnet.nonlinear.corotational3d import end_layout, frame_dim, frame_part, regularised
from femnet.nonlinear.segments import map_state, max_elements, subdivide
from femnet.solvers.base import make_solver

#: relative tolerance of ``auto``: every estimated relative change (translations,
#: rotations, load factor, energy) at every converged state of the path at most this
#: (docs/nonlinear.md, "The error estimate": the error left is 0.5-1x the estimate)
ERROR_TOL = 2.5e-4
#: the segments refined in one round: the fewest of the largest indicators that carry
#: this fraction of their sum (Doerfler marking)
MARK_FRACTION = 0.7
#: factor options of the tangent solves (the state may be unstable: LU where Cholesky fails)
_PLAIN = dict(check_floppy=False, tol=np.inf, max_refine=0)


def tangent_solver(frame, st, K=None):
    """``b -> K_t^{-1} b`` at ``st`` (``K`` its tangent, built if None): Cholesky, LU
    where the tangent is indefinite."""
    K = regularised(frame, frame.tangent(st) if K is None else K)
    for name in ("cholmod", "superlu"):
        try:
            s = make_solver(K, (name, _PLAIN))
            return lambda b, s=s: s.solve(b)[0]
        except FloppyNetworkError:
            continue
    raise FemnetError("the tangent cannot be factored even by LU")


def segment_of_interior(sub):
    """(n_dof - n_dof0,) original segment of every interior dof of ``sub``."""
    nodes = np.repeat(np.arange(len(sub.counts)), sub.counts - 1)
    return np.repeat(nodes, end_layout(frame_dim(sub.frame))[2])


#: the probe's relaxation converges to this fraction of the largest element force (the
#: force changes it measures are ~1e-3 of the forces and more where they matter)
PROBE_TOL = 1e-7
#: end-force changes below this many times the probe's resolution (the imbalance left inside
#: the segment plus the rounding floor) are not counted (a cantilever bent by an end moment,
#: mu L^2 / kappa = 1e6: its end forces, zero, changed by ~1e-7 at 512 elements)
NOISE = 4.0


def relax_interior(sub, y, lam, segments=None, tol=1e-10, max_iter=30):
    """``y`` with the interior nodes of ``segments`` (default all) moved to the nearest
    equilibrium, every other dof held (Newton, no minimisation: an unstable state stays
    on its branch).  The held dofs make every segment its own problem, a chain of
    elements clamped at its ends: its tangent is block tridiagonal (w x w blocks, one
    per interior node, w = 3 in 2D, 6 in 3D), solved for all segments of one element count at once by block
    elimination (:func:`_chain_solve`).  A segment is done where its largest interior
    residual is ``tol`` of the largest element force, or where a Newton step (halved up
    to :data:`BACKTRACK` times) no longer lowers it: at its rounding floor (stiff short
    elements round far above ``tol``), or near a critical point, where it stays as it
    is."""
    frame = sub.frame
    segs = np.arange(len(sub.counts)) if segments is None else np.unique(np.asarray(segments, np.int64))
    segs = segs[sub.counts[segs] > 1]
    result = np.array(y, float)
    if not len(segs):
        return result
    # a frame of those segments' elements alone, everything but their interior held
    # (imposed at load factor 1)
    els_all = np.flatnonzero(np.isin(sub.parent, segs))
    inner = sub.n_dof0 + np.flatnonzero(np.isin(segment_of_interior(sub), segs))
    local = np.full(frame.n_dof, -1, np.int64)
    local[inner] = np.arange(len(inner))
    ed = frame.edofs[els_all]
    edofs = np.where(ed >= 0, local[np.maximum(ed, 0)], -1)
    d0 = np.where(edofs >= 0, 0.0, frame.end_values(result, lam)[els_all])
    fr = frame_part(frame, els_all, frame.vectors[els_all], edofs, len(inner), d0=d0, springs=False)
    w = end_layout(frame_dim(frame))[2]
    where = np.full(len(frame.l0), -1, np.int64)
    where[els_all] = np.arange(len(els_all))
    offset = np.concatenate([[0], np.cumsum(sub.counts - 1)[:-1]])
    groups = []
    for c in np.unique(sub.counts[segs]):
        g = segs[sub.counts[segs] == c]
        els = where[sub.first[g][:, None] + np.arange(c)]                  # (n, c) in ``fr``
        dofs = local[sub.n_dof0 + w * (offset[g][:, None, None] + np.arange(c - 1)[None, :, None])
                     + np.arange(w)]
        groups.append((els, dofs))
    out = result[inner]

    def residual(x):
        st = fr.state(x, 1.0)
        fe = fr.element_forces(st)
        r = [fe[els[:, 1:], :w] + fe[els[:, :-1], w:] for els, _ in groups]
        return st, fe, r

    def sizes(r):                       # (per group) the largest residual of every segment
        return [np.abs(ri).max(axis=(1, 2)) for ri in r]
    try:
        st, fe, r = residual(out)
        done = [np.zeros(len(els), bool) for els, _ in groups]
        for _ in range(max_iter):
            now = sizes(r)
            scale = float(np.abs(fe).max(initial=0.0))      # (the forces of this iterate)
            done = [d | (n <= tol * scale) for d, n in zip(done, now)]
            if all(d.all() for d in done):
                result[inner] = out
                return result
            Ke = fr.tangent(st).Ke
            step = [np.zeros_like(ri) for ri in r]
            for g, ((els, dofs), ri) in enumerate(zip(groups, r)):
                D = Ke[els[:, :-1], w:, w:] + Ke[els[:, 1:], :w, :w]        # node j: the end of
                U = Ke[els[:, 1:-1], :w, w:]                                # element j, start of j + 1
                step[g] = np.where(done[g][:, None, None], 0.0, _chain_solve(D, U, -ri))
            # backtracking per segment: a segment whose residual a step does not lower is
            # tried with half of it, the others keep theirs
            t = [np.ones(len(n)) for n in now]
            good = [d.copy() for d in done]
            trial = out
            for _ in range(BACKTRACK):
                trial = out.copy()
                for (els, dofs), sg, tg in zip(groups, step, t):
                    trial[dofs] += tg[:, None, None] * sg
                try:
                    st1, fe1, r1 = residual(trial)
                except FemnetError:
                    t = [np.where(gd, tg, 0.5 * tg) for gd, tg in zip(good, t)]
                    continue
                new = sizes(r1)
                good = [gd | (m < n) for gd, m, n in zip(good, new, now)]
                if all(gd.all() for gd in good):
                    break
                t = [np.where(gd, tg, 0.5 * tg) for gd, tg in zip(good, t)]
            else:
                # no descent for some: at their rounding floor, or stuck (near a
                # critical point); their step is dropped and they stay where they were
                done = [d | ~gd for d, gd in zip(done, good)]
                t = [np.where(gd, tg, 0.0) for gd, tg in zip(good, t)]
                trial = out.copy()
                for (els, dofs), sg, tg in zip(groups, step, t):
                    trial[dofs] += tg[:, None, None] * sg
                st1, fe1, r1 = residual(trial)
            out, st, fe, r = trial, st1, fe1, r1
    except np.linalg.LinAlgError:
        return np.array(y, float)
    result[inner] = out
    return result


#: halvings of a relaxation step per segment
BACKTRACK = 6


def _chain_solve(D, U, b):
    """Solve block-tridiagonal systems (one per leading index): diagonal blocks ``D`` (n,
    k, w, w), upper blocks ``U`` (n, k - 1, w, w) (lower: their transposes), right-hand
    sides ``b`` (n, k, w); block Gaussian elimination, vectorised over ``n``."""
    n, k, w = D.shape[:3]
    Dp = np.empty_like(D)
    bp = np.empty_like(b)
    Dp[:, 0], bp[:, 0] = D[:, 0], b[:, 0]
    for j in range(1, k):
        L = np.swapaxes(U[:, j - 1], 1, 2)                                   # block (j, j - 1)
        M = np.linalg.solve(Dp[:, j - 1], np.concatenate([U[:, j - 1], bp[:, j - 1, :, None]], axis=2))
        Dp[:, j] = D[:, j] - L @ M[:, :, :w]
        bp[:, j] = b[:, j] - (L @ M[:, :, w:])[..., 0]
    x = np.empty_like(b)
    x[:, -1] = np.linalg.solve(Dp[:, -1], bp[:, -1, :, None])[..., 0]
    for j in range(k - 2, -1, -1):
        x[:, j] = np.linalg.solve(Dp[:, j], (bp[:, j] - (U[:, j] @ x[:, j + 1, :, None])[..., 0])[..., None])[..., 0]
    return x


@dataclass
class Estimate:
    """The refinement probe at one converged state (module text).

    ``eta`` (m,) energy released per segment by doubling its elements, ``df`` (m, 6)
    the change of its end forces, ``dx`` (n_dof,) the predicted change of the state,
    ``dlam`` of the load factor (arc length; 0 in load control); ``u``, ``theta``,
    ``load``, ``energy``, ``force``, ``moment`` the relative estimates (the last two
    of the segments' end forces and end moments); ``end_forces`` (m, 6) the forces the
    segments' ends exert on their nodes and ``end_change`` (m, 6) their predicted
    change; ``ref`` the doubled
    :class:`~femnet.nonlinear.segments.Subdivision` and ``y_ref`` its relaxed state
    (at the coarse state's original dofs); ``refinable`` (m,) segments that can be
    refined (twice their elements no shorter than the bending length); ``indicator`` (m,)
    what marks segments; ``rate_change`` the estimated change of ``dPi/dlam`` (with
    ``rates``; NaN without: then ``u`` .. ``moment`` are estimated, NaN with).
    """

    eta: np.ndarray
    df: np.ndarray
    dx: np.ndarray
    dlam: float
    u: float
    theta: float
    load: float
    energy: float
    force: float
    moment: float
    end_forces: np.ndarray
    end_change: np.ndarray
    ref: object
    y_ref: np.ndarray
    refinable: np.ndarray
    indicator: np.ndarray
    rate_change: float

    @property
    def value(self):
        """The largest relative estimate."""
        return float(np.nanmax([self.u, self.theta, self.load, self.energy, self.force, self.moment]))

    def describe(self):
        return (f"estimated relative error {self.value:.1e} (translations {self.u:.1e}, rotations "
                f"{self.theta:.1e}, load {self.load:.1e}, energy {self.energy:.1e}, end forces "
                f"{self.force:.1e}, end moments {self.moment:.1e})")

    def marked(self, fraction=MARK_FRACTION):
        """Segments to refine: the fewest refinable ones of the largest indicators carrying
        ``fraction`` of their sum."""
        ind = np.where(self.refinable, self.indicator, 0.0)
        total = ind.sum()
        if not total > 0:
            return np.zeros(0, np.int64)
        order = np.argsort(-ind)
        n = int(np.searchsorted(np.cumsum(ind[order]), fraction * total) + 1)
        return np.sort(order[:n])


def estimate(frame0, sub, x, lam, st, solve=None, border=None, scale=None, rates=None):
    """:class:`Estimate` of the subdivision ``sub`` of ``frame0`` at its converged state
    ``(x, lam)`` (element state ``st``).  ``solve``: ``b -> K_t^{-1} b`` at ``st``
    (default: factored here); ``border``: ``(q, t)`` for arc length, the load rate and
    the path tangent (translations), for the bordered step; ``scale``: the largest
    translation, rotation, end force and end moment the relative estimates divide by
    (:func:`magnitudes`; default this state's: a point along a path is measured
    against the largest values of the path so far, where a critical mode that has
    just appeared is small and its amplitude ill-determined); ``rates`` (m, 6): the
    rates of the segments' end values along the path, ``d/dlam`` at the converged state;
    with them the estimate is that of ``dPi/dlam`` (the stress of a sheared box) alone,
    first order by the envelope theorem, ``rate_change = sum_s df_s . rates_s`` (no
    solve: the change of the state, which near a critical point the linearised step
    overstates by orders of magnitude, enters only through the path's own rate), and
    the segments are marked by their share of it."""
    # every segment is probed with twice its elements, also one at its cap (elements no
    # shorter than the bending length, :func:`~femnet.nonlinear.segments.max_elements`):
    # the estimate says what the cap leaves; only the others can be refined
    counts2 = 2 * sub.counts
    refinable = counts2 <= max_elements(frame0)
    ref = subdivide(frame0, counts2)
    y = relax_interior(ref, map_state(sub, ref, x, lam), lam, tol=PROBE_TOL)
    st_r = ref.frame.state(y, lam)
    s_c, b_c, _ = sub.frame.energies(st)
    s_r, b_r, _ = ref.frame.energies(st_r)
    eta = sub.segment_sum(s_c + b_c) - ref.segment_sum(s_r + b_r)
    df = ref.segment_end_forces(ref.frame.element_forces(st_r)) \
        - sub.segment_end_forces(sub.frame.element_forces(st))
    fr = sub.frame
    fe = sub.segment_end_forces(fr.element_forces(st))
    W = float(s_c.sum() + b_c.sum())
    energy = float(np.abs(eta).sum() / W) if W > 0 else 0.0
    if rates is not None:
        share = np.einsum("ij,ij->i", df, rates)
        nan = np.nan
        return Estimate(eta, df, np.zeros(fr.n_dof), 0.0, nan, nan, nan, energy, nan, nan, fe, df, ref, y,
                        refinable, np.abs(eta) + np.abs(share), float(share.sum()))
    dR = np.zeros(sub.frame.n_dof)
    dR[:sub.n_dof0] = frame0.scatter(df)
    K = sub.frame.tangent(st)
    if sub.frame.n_dof == 0:                    # every dof imposed: nothing moves
        solve = lambda b: np.zeros(0)           # noqa: E731
    solve = solve or tangent_solver(sub.frame, st, K)
    dx = -solve(dR)
    dlam = 0.0
    if border is not None and sub.frame.n_dof:
        q, t = border
        xq = solve(q)
        den = float(t @ xq)
        if den != 0:
            dlam = -float(t @ dx) / den
            dx = dx + dlam * xq
    dd = fr.gather(dx)
    top = magnitudes(sub, x, lam, st) if scale is None else scale
    trans, rot, _ = end_layout(frame_dim(fr))
    u, theta = _relative(dd[:, trans], top[0]), _relative(dd[:, rot], top[1])
    ends = frame0.gather(dx[:sub.n_dof0])
    indicator = np.abs(eta) + np.abs(np.einsum("ij,ij->i", df, ends))
    # the segments' end forces move by df and by the coarse end elements' response to dx
    Kd = np.einsum("er,erj,eri,ei->ej", K.k[:len(dd)], K.F[:len(dd)], K.F[:len(dd)], dd)
    dfe = df + sub.segment_end_forces(Kd)
    # what the probe resolves: the imbalance its relaxation leaves inside each segment
    # (it stops at PROBE_TOL of the largest element force, or at rounding) and the
    # rounding of the end forces (``residual_floor``: stiff short elements round far above
    # eps); changes below NOISE times that are not counted
    fr_r = ref.frame
    left = np.bincount(segment_of_interior(ref), np.abs(fr_r.residual(y, lam, st_r)[0][ref.n_dof0:]),
                       minlength=len(sub.counts))
    noise = NOISE * (ref.segment_end_forces(fr_r.gather(fr_r.residual_floor(y, st_r, lam))) + left[:, None])
    resolved = np.maximum(np.abs(dfe) - noise, 0.0)
    force, moment = _relative(resolved[:, trans], top[2]), _relative(resolved[:, rot], top[3])
    return Estimate(eta, df, dx, dlam, u, theta, abs(dlam) / abs(lam) if lam else 0.0, energy, force, moment,
                    fe, dfe, ref, y, refinable, indicator, np.nan)


#: a magnitude is at least this fraction of what its partner gives over the longest segment
#: ``l`` (rotations ``u / l``, forces ``M / l``, moments ``F l``): a quantity that is zero but
#: for rounding (the moments of a straight bar in tension, the rotations of a straight
#: column along a skew axis in 3D, 1e-18) is not divided by its rounding
MAGNITUDE_FLOOR = 1e-6


def magnitudes(sub, x, lam, st):
    """(4,) the largest translation, rotation, segment end force and end moment of the
    state ``(x, lam)`` of ``sub`` (element state ``st``), each at least
    :data:`MAGNITUDE_FLOOR` of its partner's."""
    d = sub.frame.end_values(x, lam)
    fe = sub.segment_end_forces(sub.frame.element_forces(st))
    trans, rot, _ = end_layout(frame_dim(sub.frame))
    u, th, f, m = (np.abs(v).max(initial=0.0) for v in (d[:, trans], d[:, rot], fe[:, trans], fe[:, rot]))
    l = float(np.max(sub.frame.l0[sub.first] * sub.counts, initial=0.0))
    if l > 0:
        th, f, m = max(th, MAGNITUDE_FLOOR * u / l), max(f, MAGNITUDE_FLOOR * m / l), max(m, MAGNITUDE_FLOOR * f * l)
    return np.array([u, th, f, m])


def _relative(change, top):
    return float(np.abs(change).max(initial=0.0)) / top if top > 0 else 0.0


def refined_state(frame0, sub, x, lam, est, segments):
    """``(Subdivision, y)``: ``sub`` with ``segments`` in twice their elements, and the
    state ``x`` carried over: the coarse values where nothing changed, the probe's
    relaxed interior (``est.y_ref``) on the refined segments."""
    counts = sub.counts.copy()
    counts[segments] = est.ref.counts[segments]
    new = subdivide(frame0, counts)
    y = map_state(sub, new, x, lam)
    if len(segments):
        y_ref = map_state(est.ref, new, est.y_ref, lam)
        owner = segment_of_interior(new)
        take = new.n_dof0 + np.flatnonzero(np.isin(owner, segments))
        y[take] = y_ref[take]
    return new, y
