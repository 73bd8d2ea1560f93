"""The paper's disc geometry: a rigid circular wall of radius ``R`` around a
randomly chosen crosslink (the origin).

Sticks are deposited with centres uniform in a disc of radius ``R + L``
about 0; the origin is a crosslink within ``L/2`` of 0, so every stick that
reaches into the wall circle is present (its centre lies within ``R + L/2``
of the origin): the disc is fully covered.  Sticks are truncated at the
circle, the truncation points are pinned, crossings outside are dropped and
the result is pruned (:func:`~femnet.network.topology.build_topology`).
Positions are returned relative to the origin.
"""

import numpy as np

from femnet.errors import FemnetError
from femnet.network.density import q_from_L_over_lc, stiffness
from femnet.network.model import Network
from femnet.network.sticks import deposit_disc, find_crossings, measure_lc
from femnet.network.topology import build_topology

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


def make_disc_network(L_over_lc, R, seed, l_b=None, lam=None, L=1.0, mu=1.0,
                      min_segment=MIN_SEGMENT, max_tries=50):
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
    r_dep = R + L
    n = int(round(q * np.pi * r_dep ** 2 / L ** 2))
    sticks = deposit_disc(n, r_dep, L, rng)
    cr = find_crossings(sticks)
    full = np.hypot(*sticks.centres.T) <= r_dep - L
    l_c = measure_lc(sticks, cr, full)

    near = np.nonzero(np.hypot(*cr.xy.T) < 0.5 * L)[0]
    if len(near) == 0:
        raise FemnetError(f"no crosslink near the centre at L/l_c = {L_over_lc}: density too low")
    candidates = rng.permutation(near)[:max_tries]
    for c in candidates:
        origin = cr.xy[c]
        inside = np.hypot(*(cr.xy - origin).T) < R
        sub = type(cr)(cr.pairs[inside], cr.s[inside], cr.xy[inside] - origin)
        bf, bs, bxy = truncate_to_disc(sticks, origin, R)
        topo = build_topology(n, sticks.tangents, sub, bf, bs, bxy - origin,
                              min_length=min_segment * l_c_target)
        node = topo["crossing_node"][np.searchsorted(np.nonzero(inside)[0], c)]
        if node < 0 or not (~topo["boundary"]).any():
            continue
        used, fil = np.unique(topo["filament"], return_inverse=True)
        o_fil = np.searchsorted(used, cr.pairs[c][rng.permutation(2)])
        return Network(
            points=topo["points"], segments=topo["segments"], filament=fil.astype(np.int64),
            boundary=topo["boundary"], filament_angle=sticks.angles[used],
            L=float(L), mu=float(mu), l_b=l_b, kappa=kappa, l_c=l_c,
            L_over_lc=float(L_over_lc), lam=lam, R=float(R),
            seed=seed if isinstance(seed, (int, np.integer)) else -1,
            origin=int(node), origin_filaments=o_fil.astype(np.int64),
            n_contracted=topo["n_contracted"], min_segment=min_segment * l_c_target)
    raise FemnetError(
        f"no connected load-bearing network spans the disc at L/l_c = {L_over_lc}, R = {R} "
        f"(tried {len(candidates)} origins): density too low")
