r"""Random straight rods in a periodic box: the 3D Mikado network.

``N`` rods of length ``L`` with centres uniform in the periodic box
``[Wx, Wy, Wz]`` and directions uniform on the sphere.  Rods in 3D do not
cross: two rods are crosslinked where they pass within the *capture distance*
``D`` (closest approach of the two segments, periodic images included), by one
node at the midpoint of the closest points.  ``crosslink="tie"`` (default)
keeps every rod exactly straight (its segments end at its own closest point,
``end_offset`` from the node); ``"midpoint"`` ends them at the node (kinked
rods, :func:`segment_tilt`).

The rod number comes from the closed-form excluded volume (Steiner's formula,
Onsager's spherocylinder) and the split of a rod's crosslinks between its
interior and its ends (:func:`contact_split`, :func:`lc_over_L_capture`,
inverted by :func:`nu_from_L_over_lc_capture`; :func:`rod_number`).  Pruning
is the 2D one (:func:`~femnet.network.topology.build_topology`), and the kept
clusters wrap the torus (``wrap="all"``: winding rank 3).  The neighbour search
is a k-d tree over pieces of the rods, then a vectorised segment-segment
closest approach.  docs/3d.md ("Random rods") has the derivations, the two
crosslink geometries compared and the measured densities.
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.spatial import cKDTree

from femnet.errors import FemnetError, NoSpanningClusterError
from femnet.network.density import nu_from_L_over_lc, stiffness
from femnet.network.disc import MIN_SEGMENT, as_generator, check_positive
from femnet.network.model3d import Network3D, azimuth
from femnet.network.periodic import minimum_image, unwrap, wrapping_rank
from femnet.network.sticks import Crossings, measure_lc
from femnet.network.topology import build_topology

#: default capture distance, in units of the requested l_c
CAPTURE = 0.05
WRAP3 = {"all": 3, "any": 1}
CROSSLINKS = ("tie", "midpoint")
ROD_COUNTS = ("exact", "uniform")
#: largest number of pieces per rod in the neighbour search
MAX_PIECES = 64
#: candidate piece pairs per vectorised batch
CHUNK = 1 << 21


@dataclass(frozen=True)
class Rods:
    """Deposited rods: ``centres`` (N, 3) in [0, W), unit ``tangents`` (N, 3),
    common length ``L``, periodic ``box`` (3,).  A point of rod ``i`` is
    ``centres[i] + s tangents[i]``, ``|s| <= L/2``."""

    centres: np.ndarray
    tangents: np.ndarray
    L: float
    box: np.ndarray

    def __len__(self):
        return len(self.centres)


@dataclass(frozen=True)
class Contacts:
    """Rod pairs closer than the capture distance.

    ``pairs`` (k, 2) int rod indices (``i < j``), ``s`` (k, 2) arc coordinates
    of the closest points on each rod, ``dist`` (k,) their distance,
    ``xy`` (k, 3) the crosslink node (midpoint of the closest points, wrapped
    into the box), ``gap`` (k, 3) vector from the point on rod i to the point
    on rod j (minimum image).
    """

    pairs: np.ndarray
    s: np.ndarray
    dist: np.ndarray
    xy: np.ndarray
    gap: np.ndarray

    def crossings(self):
        """The same as :class:`~femnet.network.sticks.Crossings` (pairs, s, xy)."""
        return Crossings(self.pairs, self.s, self.xy)


def as_box3(box, L=1.0, capture=0.0):
    """``(Wx, Wy, Wz)`` float array from a scalar or triple; every side ``> 2 (L + capture)``."""
    b = np.broadcast_to(np.asarray(box, dtype=float), (3,)).copy()
    lim = 2.0 * (L + capture)
    if not np.all(np.isfinite(b)) or np.any(b <= lim):
        raise FemnetError(f"periodic box sides must exceed 2 (L + capture) = {lim:g} (got {b.tolist()})")
    return b


def excluded_volume(L, D):
    r"""Orientation-averaged excluded volume of two isotropic rods within ``D``:
    :math:`\frac{\pi}{2}L^2 D + 2\pi L D^2 + \frac{4\pi}{3}D^3` (module docstring)."""
    return 0.5 * np.pi * L * L * D + 2.0 * np.pi * L * D * D + 4.0 * np.pi / 3.0 * D ** 3


def contacts_per_rod(n_rods, volume, L, D):
    """Mean crosslinks per rod ``(N - 1) V_ex / V`` for ``N`` rods in volume ``V``."""
    return (n_rods - 1) * excluded_volume(L, D) / volume


def contact_split(L, D):
    """``(f_u, f_e)``: the fractions of a rod's crosslinks placed uniformly along it
    and at *each* of its two ends (``f_u + 2 f_e = 1``; module docstring)."""
    f_u = (0.5 * np.pi * L * L * D + np.pi * L * D * D) / excluded_volume(L, D)
    return f_u, 0.5 * (1.0 - f_u)


def lc_over_L_capture(nu, D_over_L):
    r"""Mean crosslink spacing ``l_c/L`` of rods with ``nu`` Poisson crosslinks, a
    fraction :func:`contact_split` of them at the rod ends (module docstring);
    :func:`~femnet.network.density.lc_over_L` as ``D_over_L -> 0``."""
    nu = np.asarray(nu, dtype=float)
    f_u, f_e = contact_split(1.0, float(D_over_L))
    nu_u, q = f_u * nu, np.exp(-f_e * nu)
    g = -np.expm1(-nu_u) / nu_u                       # (1 - e^-nu_u) / nu_u
    span = (1.0 - q) ** 2 + 2.0 * q * (1.0 - q) * (1.0 - g) + q * q * (1.0 + np.exp(-nu_u) - 2.0 * g)
    return span / (nu - 1.0 + np.exp(-nu))


def nu_from_L_over_lc_capture(L_over_lc, D_over_L):
    """Invert :func:`lc_over_L_capture`: crosslinks per rod giving ``L/l_c`` (``> 3``)."""
    target = float(L_over_lc)
    if not np.isfinite(target) or target <= 3.0:
        raise FemnetError(f"L/l_c must be a number > 3 (got {L_over_lc!r})")
    return brentq(lambda nu: 1.0 / lc_over_L_capture(nu, D_over_L) - target, 1e-6, 10.0 * target + 10.0,
                  xtol=1e-13, rtol=1e-13)


def rod_number(L_over_lc, box, L=1.0, capture=None, rod_count="exact"):
    """``(N, capture)``: rods giving ``L/l_c`` in ``box`` (closed form, module docstring).

    ``capture`` defaults to ``CAPTURE * l_c``; returns the number of rods and
    the capture distance used.  ``rod_count="exact"`` (default) inverts
    :func:`lc_over_L_capture` (end crosslinks counted); ``"uniform"`` the
    uniform-position :func:`~femnet.network.density.lc_over_L`, the rod number
    before 2026-12-18, which realizes an ``l_c`` longer by ``O(D/L)``.
    """
    check_positive(L_over_lc=L_over_lc, L=L)
    if rod_count not in ROD_COUNTS:
        raise FemnetError(f"rod_count must be one of {ROD_COUNTS} (got {rod_count!r})")
    l_c = L / float(L_over_lc)
    D = CAPTURE * l_c if capture is None else float(capture)
    if not np.isfinite(D) or D <= 0 or D >= L:
        raise FemnetError(f"capture distance must lie in (0, L) = (0, {L:g}) (got {D})")
    box = as_box3(box, L, D)
    nu = nu_from_L_over_lc_capture(L_over_lc, D / L) if rod_count == "exact" else nu_from_L_over_lc(L_over_lc)
    V = float(np.prod(box))
    return 1 + int(round(nu * V / excluded_volume(L, D))), D


def deposit_rods(n, box, L, rng):
    """``n`` rods: centres uniform in ``box``, then directions uniform on the sphere."""
    box = np.asarray(box, dtype=float)
    centres = rng.random((n, 3)) * box
    t = rng.standard_normal((n, 3))
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return Rods(centres, t, float(L), box)


def closest_approach(d, t1, h1, t2, h2):
    """Closest points of segments ``s t1`` (``|s| <= h1``) and ``d + u t2`` (``|u| <= h2``).

    Vectorised over rows: ``d`` (k, 3) offset of the second centre from the
    first, ``t1, t2`` (k, 3) unit tangents, ``h1, h2`` (k,) half lengths.
    Returns ``(s, u, gap)``; ``gap = d + u t2 - s t1`` (k, 3).  The exact
    minimiser of the convex quadratic over the rectangle (clamp, re-solve,
    clamp; Ericson, *Real-Time Collision Detection* 5.1.9); parallel pairs take
    ``s = 0`` first.
    """
    b = np.einsum("ij,ij->i", t1, t2)
    e = np.einsum("ij,ij->i", t1, d)
    f = np.einsum("ij,ij->i", t2, d)
    den = 1.0 - b * b
    par = den <= 1e-12
    with np.errstate(divide="ignore", invalid="ignore"):
        s0 = np.where(par, 0.0, (e - b * f) / np.where(par, 1.0, den))
    s0 = np.clip(s0, -h1, h1)
    u0 = b * s0 - f
    u = np.clip(u0, -h2, h2)
    s = np.where(u != u0, np.clip(e + b * u, -h1, h1), s0)
    gap = d + u[:, None] * t2 - s[:, None] * t1
    return s, u, gap


def find_contacts(rods, capture, pieces=None):
    """All rod pairs within ``capture`` (periodic), see :class:`Contacts`.

    ``pieces``: pieces per rod in the k-d tree search (default ``L/(2 D)``,
    between 1 and :data:`MAX_PIECES`); the result does not depend on it.
    """
    L, D, box = rods.L, float(capture), as_box3(rods.box, rods.L, capture)
    N = len(rods)
    P = int(np.clip(np.ceil(L / (2 * D)), 1, MAX_PIECES)) if pieces is None else int(pieces)
    hp = 0.5 * L / P
    off = -0.5 * L + (np.arange(P) + 0.5) * (L / P)                         # (P,) piece centres on a rod
    c = (rods.centres[:, None, :] + off[None, :, None] * rods.tangents[:, None, :]).reshape(-1, 3)
    c = np.mod(c, box)
    c[c >= box] = 0.0                                                    # rounding up to the box side
    if N * P < 2:
        pp = np.zeros((0, 2), np.int64)
    else:
        pp = cKDTree(c, boxsize=box).query_pairs(2 * hp + D, output_type="ndarray")
    parts = []
    for q in range(0, len(pp), CHUNK):          # bounded temporaries: (CHUNK, 3) arrays
        pq = pp[q:q + CHUNK]
        qi, qj = pq[:, 0] // P, pq[:, 1] // P
        other = qi != qj
        pq, qi, qj = pq[other], qi[other], qj[other]
        d = minimum_image(c[pq[:, 1]] - c[pq[:, 0]], box)
        h = np.full(len(pq), hp)
        s, u, gap = closest_approach(d, rods.tangents[qi], h, rods.tangents[qj], h)
        dist = np.linalg.norm(gap, axis=1)
        near = dist <= D
        parts.append((qi[near], qj[near], s[near] + off[pq[near, 0] % P],
                      u[near] + off[pq[near, 1] % P], gap[near], dist[near]))
    if parts:
        ri, rj, s, u, gap, dist = (np.concatenate(z) for z in zip(*parts))
    else:
        ri = rj = np.zeros(0, np.int64)
        s = u = dist = np.zeros(0)
        gap = np.zeros((0, 3))
    # order each pair i < j, then keep the closest piece pair of every rod pair
    swap = ri > rj
    ri, rj = np.where(swap, rj, ri), np.where(swap, ri, rj)
    s, u = np.where(swap, u, s), np.where(swap, s, u)
    gap = np.where(swap[:, None], -gap, gap)
    order = np.lexsort((dist, rj, ri))
    ri, rj, s, u, gap, dist = ri[order], rj[order], s[order], u[order], gap[order], dist[order]
    first = np.ones(len(ri), bool)
    first[1:] = (ri[1:] != ri[:-1]) | (rj[1:] != rj[:-1])
    ri, rj, s, u, gap, dist = ri[first], rj[first], s[first], u[first], gap[first], dist[first]
    pi = rods.centres[ri] + s[:, None] * rods.tangents[ri]
    xy = np.mod(pi + 0.5 * gap, box)
    return Contacts(np.column_stack([ri, rj]).astype(np.int64), np.column_stack([s, u]),
                    dist, xy, gap)


def windings3(xyz, a, b, box):
    """(m, 3) integer windings of segments ``a -> b`` (minimum-image vectors) and
    (n,) component labels: :func:`femnet.network.periodic.unwrap` per coordinate
    pair (it is separable by coordinate; the BFS tree is the same)."""
    _, w01, label = unwrap(xyz[:, :2], a, b, box[:2])
    _, w2, _ = unwrap(xyz[:, [2, 2]], a, b, box[[2, 2]])
    return np.column_stack([w01, w2[:, 0]]), label


def wrapping_clusters(xyz, a, b, box, n_comp, label, need):
    """(n_comp,) bool: components (``label`` of every node) with winding rank ``>= need``."""
    if len(a) == 0:
        return np.zeros(n_comp, bool), np.zeros(n_comp, np.int64)
    w, _ = windings3(xyz, a, b, box)
    rank = wrapping_rank(w, label[a], n_comp)
    return rank >= need, rank


def prune_contacts(rods, contacts, min_length=0.0, wrap="all"):
    """Load-bearing nodes and segments of crosslinked rods (2D pruning, 3D windings).

    Returns dict ``points`` (n, 3), ``segments`` (m, 2), ``filament`` (m,)
    (rod index), ``shift`` (m, 3), ``crossing_node`` (k,), ``n_contracted``,
    ``rank`` (winding rank of every candidate cluster).
    """
    if wrap not in WRAP3:
        raise FemnetError(f"wrap must be one of {tuple(WRAP3)} (got {wrap!r})")
    box = rods.box
    k = len(contacts.pairs)
    xyz = contacts.xy
    # build_topology carries (k, 2) positions; hand it the crossing index and map back
    tag = np.column_stack([np.arange(k, dtype=float), np.zeros(k)])
    record = {}

    def anchored(lab, boundary, n_comp, seg, seg_f):
        keep, rank = wrapping_clusters(xyz, seg[:, 0], seg[:, 1], box, n_comp, lab, WRAP3[wrap])
        record["rank"] = rank
        return keep

    empty = np.zeros(0)
    topo = build_topology(len(rods), np.zeros((len(rods), 2)), Crossings(contacts.pairs, contacts.s, tag),
                          empty.astype(np.int64), empty, np.zeros((0, 2)), min_length=min_length,
                          box=None, anchored=anchored)
    idx = topo["points"][:, 0].astype(np.int64)
    points = xyz[idx]
    a, b = topo["segments"].T
    v = minimum_image(points[b] - points[a], box)
    shift = np.round((points[a] + v - points[b]) / box).astype(np.int64)
    return dict(points=points, segments=topo["segments"], filament=topo["filament"], shift=shift,
                crossing_node=topo["crossing_node"], n_contracted=topo["n_contracted"],
                rank=record.get("rank", np.zeros(0, np.int64)))


def tie_offsets(rods, contacts, topo):
    """End offsets (m, 2, 3) and shifts (m, 3) that keep every rod exactly straight.

    A segment of rod ``f`` from node ``a`` to node ``b`` ends at the rod's own
    closest points ``c_f + s t_f`` (``s`` the arc coordinate of the rod's
    crosslink at that node; of a contracted node, the last crosslink of the
    rod in it at end a and the first at end b), not at the shared node:
    ``end_offset = c_f + s t_f - points[node]`` (minimum image, at most about
    ``D/2``), and the segment vector is exactly ``(s_b - s_a) t_f``.
    """
    box, n = rods.box, len(topo["points"])
    seg, fil = topo["segments"], topo["filament"]
    cn = topo["crossing_node"]
    live = cn >= 0
    f_inc = np.concatenate([contacts.pairs[live, 0], contacts.pairs[live, 1]])
    s_inc = np.concatenate([contacts.s[live, 0], contacts.s[live, 1]])
    key = f_inc * n + np.concatenate([cn[live], cn[live]])
    uk, inv = np.unique(key, return_inverse=True)
    s_lo = np.full(len(uk), np.inf)
    s_hi = np.full(len(uk), -np.inf)
    np.minimum.at(s_lo, inv, s_inc)
    np.maximum.at(s_hi, inv, s_inc)
    ka, kb = fil * n + seg[:, 0], fil * n + seg[:, 1]
    ia, ib = np.searchsorted(uk, ka), np.searchsorted(uk, kb)
    if len(seg) and (np.any(uk[np.minimum(ia, len(uk) - 1)] != ka) or np.any(uk[np.minimum(ib, len(uk) - 1)] != kb)):
        raise FemnetError("internal: a segment end has no crosslink of its rod")
    sa, sb = s_hi[ia], s_lo[ib]
    c, t = rods.centres[fil], rods.tangents[fil]
    pts = topo["points"]
    off_a = minimum_image(c + sa[:, None] * t - pts[seg[:, 0]], box)
    off_b = minimum_image(c + sb[:, None] * t - pts[seg[:, 1]], box)
    v = (sb - sa)[:, None] * t
    shift = np.round((pts[seg[:, 0]] + off_a + v - off_b - pts[seg[:, 1]]) / box).astype(np.int64)
    return np.stack([off_a, off_b], axis=1), shift


def make_rod_network(L_over_lc, box, seed, l_b=None, lam=None, capture=None, L=1.0, mu=1.0,
                     min_segment=MIN_SEGMENT, wrap="all", crosslink="tie", rod_count="exact"):
    """Generate one pruned periodic network of random rods (the 3D Mikado network).

    Parameters
    ----------
    L_over_lc : float
        density as rod length over mean crosslink spacing (``> 3``).
    box : float or (3,) float
        box sides ``[Wx, Wy, Wz]`` in the unit of ``L``, each ``> 2 (L + capture)``.
    seed : int, SeedSequence or Generator
        draws: centres (N, 3), then directions (N, 3 normals).
    l_b, lam : float
        bending length ``sqrt(kappa/mu)`` or nonaffinity length (exactly one).
    capture : float, optional
        capture distance ``D`` (length); default ``0.05 l_c`` with ``l_c = L/L_over_lc``.
    min_segment : float
        contraction threshold in units of the requested ``l_c``.
    wrap : ``"all"`` | ``"any"``
        keep clusters of winding rank 3 (default) or >= 1.
    crosslink : ``"tie"`` | ``"midpoint"``
        ``"tie"`` (default): rods exactly straight, each rod's segments end at
        its own closest point, tied to the shared midpoint node
        (``end_offset``); ``"midpoint"``: segments end at the node, rods kink
        by up to ``D/2`` at each crosslink (module docstring).
    rod_count : ``"exact"`` | ``"uniform"``
        ``"exact"`` (default): the rod number whose mean crosslink spacing,
        end crosslinks included, is the requested ``l_c``; ``"uniform"``: the
        rod number before 2026-12-18 (crosslinks taken uniform along the rods;
        realized ``l_c`` longer by ``O(D/L)``), to reproduce earlier results
        (:func:`rod_number`).

    Returns
    -------
    Network3D
        ``points`` (n, 3), ``shift`` (m, 3), ``box`` (3,), ``filament_tangent``
        (nf, 3), measured ``l_c`` (mean crosslink spacing along the deposited
        rods, before pruning), ``capture``, ``n_rods``, ``end_offset``
        (m, 2, 3) for ``crosslink="tie"`` (None for ``"midpoint"``).

    Raises
    ------
    FemnetError
        bad input, or no cluster wraps (below the rigidity/percolation threshold).
    """
    check_positive(L_over_lc=L_over_lc, L=L, mu=mu, l_b=l_b, lam=lam)
    if min_segment < 0:
        raise FemnetError("min_segment must be >= 0")
    if wrap not in WRAP3:
        raise FemnetError(f"wrap must be one of {tuple(WRAP3)} (got {wrap!r})")
    if crosslink not in CROSSLINKS:
        raise FemnetError(f"crosslink must be one of {CROSSLINKS} (got {crosslink!r})")
    n, D = rod_number(L_over_lc, box, L, capture, rod_count)
    box = as_box3(box, L, D)
    rng = as_generator(seed)
    l_c_target = L / L_over_lc
    l_b, kappa, lam = stiffness(l_c_target, L=L, mu=mu, l_b=l_b, lam=lam)
    rods = deposit_rods(n, box, L, rng)
    con = find_contacts(rods, D)
    l_c = measure_lc(rods, con.crossings(), np.ones(n, bool))
    topo = prune_contacts(rods, con, min_length=min_segment * l_c_target, wrap=wrap)
    if len(topo["segments"]) == 0:
        best = int(topo["rank"].max(initial=0))
        raise NoSpanningClusterError(
            f"no cluster of rods wraps the periodic box{' in three directions' if wrap == 'all' else ''} "
            f"at L/l_c = {L_over_lc:g}, box = {box.tolist()} (best winding rank {best}): floppy")
    offset, shift = None, topo["shift"]
    if crosslink == "tie":
        offset, shift = tie_offsets(rods, con, topo)
    used, fil = np.unique(topo["filament"], return_inverse=True)
    t = rods.tangents[used]
    return Network3D(
        points=topo["points"], segments=topo["segments"], filament=fil.astype(np.int64),
        boundary=np.zeros(len(topo["points"]), bool), filament_angle=azimuth(t),
        L=float(L), mu=float(mu), l_b=l_b, kappa=kappa, l_c=l_c, L_over_lc=float(L_over_lc),
        lam=lam, R=np.nan, seed=seed if isinstance(seed, (int, np.integer)) else -1,
        shift=shift, box=box, n_contracted=topo["n_contracted"],
        min_segment=min_segment * l_c_target, filament_tangent=t, capture=D, n_rods=n,
        end_offset=offset)



def segment_tilt(net):
    """(m,) angle (rad) between each segment and its rod's axis ``filament_tangent``:
    the kink the shared midpoint nodes put into the rods (module docstring)."""
    v = net.segment_vectors()
    t = net.filament_tangent[net.filament]
    return np.arctan2(np.linalg.norm(np.cross(v, t), axis=1), np.einsum("ij,ij->i", v, t))
