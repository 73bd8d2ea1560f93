"""The paper's disc geometry: a rigid circular wall of radius ``R`` around a
randomly chosen crosslink (the origin).

A crosslink "chosen at random" from a homogeneous stick network is sampled
exactly through the Palm distribution: a Poisson stick process (centres
uniform in a disc of radius ``R + L/2``, so every stick that reaches into the
wall circle is present) plus two sticks planted through the origin, with
independent uniform positions along them and relative angle weighted by
``|sin|`` (the crossing probability of two sticks).  By the Slivnyak-Mecke
theorem this is the network seen from a typical crosslink; no search for a
crosslink near the centre, and no deposition beyond what the disc needs.
Sticks are truncated at the circle, the truncation points are pinned,
crossings outside are dropped and the result is pruned
(:func:`~femnet.network.topology.build_topology`).  If the origin does not
survive pruning (it sits in a part that carries no load) a fresh network is
drawn.  Positions are relative to the origin.
"""

import numpy as np

from femnet.errors import FemnetError
from femnet.network.density import q_from_L_over_lc, stiffness
from femnet.network.model import Network
from femnet.network.sticks import Sticks, deposit_disc, find_crossings
from femnet.network.topology import build_topology
from femnet.timing import stage

#: default contraction threshold for ultra-short segments, in units of l_c
#: (docs/performance.md measures its error: <1e-4 relative at the origin)
MIN_SEGMENT = 1e-3


def as_generator(seed):
    """A ``numpy.random.Generator`` from an int seed, SeedSequence or Generator."""
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None:
        raise FemnetError("a seed is required (reproducible randomness)")
    return np.random.default_rng(seed)


def check_positive(**values):
    for name, v in values.items():
        if v is None:
            continue
        if not np.isfinite(v) or v <= 0:
            raise FemnetError(f"{name} must be a positive number (got {v})")


def truncate_to_disc(sticks, origin, R):
    """Wall points of the sticks on the circle ``|x - origin| = R``.

    Returns ``(fil, s, xy)`` for every point where a stick leaves the disc.
    """
    t = sticks.tangents
    p = sticks.centres - origin
    b = np.einsum("ij,ij->i", p, t)
    disc = b * b - np.einsum("ij,ij->i", p, p) + R * R
    ok = disc > 0
    root = np.sqrt(np.where(ok, disc, 0.0))
    s_lo, s_hi = -b - root, -b + root
    half = 0.5 * sticks.L
    inside = ok & (s_lo < half) & (s_hi > -half)
    lo = inside & (s_lo > -half)
    hi = inside & (s_hi < half)
    fil = np.concatenate([np.nonzero(lo)[0], np.nonzero(hi)[0]])
    s = np.concatenate([s_lo[lo], s_hi[hi]])
    xy = sticks.centres[fil] + s[:, None] * t[fil]
    return fil, s, xy


def _palm_sticks(n, radius, L, rng):
    """``n`` Poisson sticks in a disc plus two planted through the origin (last two)."""
    s = deposit_disc(n, radius, L, rng)
    phi1 = 2 * np.pi * rng.random()
    phi2 = phi1 + np.arccos(1 - 2 * rng.random())    # relative angle ~ |sin|
    angles = np.array([phi1, phi2])
    offset = (rng.random(2) - 0.5) * L                # the origin's arc position
    centres = -offset[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
    return Sticks(np.vstack([s.centres, centres]), np.concatenate([s.angles, angles]), L)


def _measure_lc(sticks, cr, R, exclude=()):
    """Mean crosslink spacing from gaps whose midpoint lies within ``rho`` of the
    origin (midpoint selection is length-unbiased); every stick that could cut
    such a gap of length < ``2 (R - rho)`` was deposited.  The planted sticks
    (``exclude``) are left out."""
    rho = max(R - 0.25 * sticks.L, 0.5 * R)
    f = cr.pairs.ravel()
    s = cr.s.ravel()
    order = _by_stick_then_arc(f, s)
    f, s = f[order], s[order]
    same = (f[1:] == f[:-1]) & ~np.isin(f[1:], exclude)
    mid_s = 0.5 * (s[1:] + s[:-1])
    fm = f[1:]
    mid = sticks.centres[fm] + mid_s[:, None] * sticks.tangents[fm]
    gaps = (s[1:] - s[:-1])[same & (np.hypot(*mid.T) < rho)]
    return float(gaps.mean()) if len(gaps) else float("nan")


def _by_stick_then_arc(f, s):
    """``np.lexsort((s, f))``, the same permutation (both passes stable),
    faster: the stick pass is a radix sort of 16-bit labels where they fit."""
    order = np.argsort(s, kind="stable")
    key = f[order]
    if len(key) and 0 <= key.min() and key.max() < 2 ** 16:
        key = key.astype(np.uint16)
    return order[np.argsort(key, kind="stable")]


def disc_from_sticks(sticks, R, origin_sticks, min_length, rng, **params):
    """Disc network of radius ``R`` about 0 from given sticks.

    ``origin_sticks`` are the two sticks whose crossing (at 0) is the origin;
    the first is the axis ``n`` unless ``rng`` swaps them at random.  Other
    keyword arguments become :class:`Network` fields.  Returns ``None`` if the
    origin does not survive pruning.
    """
    with stage("generate"):
        cr = find_crossings(sticks)
        inside = np.hypot(*cr.xy.T) < R
        cr = type(cr)(cr.pairs[inside], cr.s[inside], cr.xy[inside])
        pair = np.sort(origin_sticks)
        o = np.nonzero((cr.pairs[:, 0] == pair[0]) & (cr.pairs[:, 1] == pair[1]))[0]
        if len(o) != 1 or np.hypot(*cr.xy[o[0]]) > 1e-12 * sticks.L:
            raise FemnetError("the origin sticks do not cross at the origin")
    with stage("prune"):
        bf, bs, bxy = truncate_to_disc(sticks, np.zeros(2), R)
        topo = build_topology(len(sticks), sticks.tangents, cr, bf, bs, bxy, min_length=min_length)
    node = topo["crossing_node"][o[0]]
    if node < 0 or not (~topo["boundary"]).any():
        return None
    used, fil = np.unique(topo["filament"], return_inverse=True)
    order = rng.permutation(2) if rng is not None else np.arange(2)
    o_fil = np.searchsorted(used, np.asarray(origin_sticks)[order])
    with stage("generate"):
        l_c = _measure_lc(sticks, cr, R, exclude=origin_sticks)
    return Network(points=topo["points"], segments=topo["segments"], filament=fil.astype(np.int64),
                   boundary=topo["boundary"], filament_angle=sticks.angles[used],
                   L=sticks.L, l_c=l_c, R=float(R), origin=int(node),
                   origin_filaments=o_fil.astype(np.int64), n_contracted=topo["n_contracted"],
                   min_segment=min_length, **params)


def make_disc_network(L_over_lc, R, seed, l_b=None, lam=None, L=1.0, mu=1.0,
                      min_segment=MIN_SEGMENT, max_tries=10):
    """Generate one pruned disc network.

    Parameters
    ----------
    L_over_lc : float
        density as filament length over mean crosslink spacing.
    R : float
        wall radius (same unit as ``L``).
    seed : int, SeedSequence or Generator
    l_b, lam : float
        bending length ``sqrt(kappa/mu)`` or nonaffinity length (one of them).
    max_tries : int
        draws allowed until the origin lies on a load-bearing cluster that
        reaches the wall (the number needed is recorded as ``n_redrawn``).
    min_segment : float
        segments shorter than ``min_segment * l_c`` are contracted (the rigid
        limit); ``l_c = L / L_over_lc`` is the requested spacing.

    Returns
    -------
    Network
    """
    check_positive(L_over_lc=L_over_lc, R=R, L=L, mu=mu, l_b=l_b, lam=lam)
    if min_segment < 0:
        raise FemnetError("min_segment must be >= 0")
    rng = as_generator(seed)
    l_c_target = L / L_over_lc
    l_b, kappa, lam = stiffness(l_c_target, L=L, mu=mu, l_b=l_b, lam=lam)
    q = q_from_L_over_lc(L_over_lc)
    r_dep = R + 0.5 * L
    for attempt in range(max_tries):
        with stage("generate"):
            sticks = _palm_sticks(rng.poisson(q * np.pi * r_dep ** 2 / L ** 2), r_dep, L, rng)
        net = disc_from_sticks(sticks, R, origin_sticks=(len(sticks) - 2, len(sticks) - 1),
                               min_length=min_segment * l_c_target, rng=rng,
                               l_b=l_b, kappa=kappa, lam=lam, mu=float(mu),
                               L_over_lc=float(L_over_lc),
                               seed=seed if isinstance(seed, (int, np.integer)) else -1,
                               n_redrawn=attempt)
        if net is not None:
            return net
    raise FemnetError(
        f"no connected load-bearing network spans the disc at L/l_c = {L_over_lc}, R = {R} "
        f"(tried {max_tries} networks): density too low")
