r"""Periodic Mikado networks in a rectangular box (for bulk moduli).

Sticks are deposited with centres uniform in the box ``(Lx, Ly)`` (both
``> 2 L``) and wrap across its edges; crossings are found with the
minimum-image convention (:func:`~femnet.network.sticks.find_crossings`), so
filaments cross across the edges too.  There are no wall points: the same
pruning as for the disc (filaments with fewer than two crossings, repeatedly),
the same segment construction and the same contraction of ultra-short
segments (:func:`~femnet.network.topology.build_topology`).

Which clusters are kept
-----------------------
A finite cluster (one that does not wrap around the torus) cannot carry a
macroscopic strain: it just floats in the periodic fluctuation field.  A
cluster *wraps* iff some cycle of it has a non-zero net periodic image
shift.  We unwrap node positions along a BFS spanning tree of each cluster
(``u[b] = u[a] + v_ab``, segment vectors by minimum image, exact because a
segment is shorter than ``L < box/2``) and read off for every segment the
integer *winding* ``w = (u[a] + v_ab - u[b]) / box``: it is zero on tree
segments and, on every other segment, the image shift of the cycle it
closes.  The windings of a cluster span its winding lattice.

``wrap="both"`` (default) keeps clusters whose winding vectors span 2D (rank 2:
the cluster is connected to its own images in two independent directions),
the condition for a full 2D elastic tensor; ``wrap="any"`` keeps clusters
with any non-zero winding (a strip wrapping in one direction only has zero
stiffness against the perpendicular strain).  In the plane only one rank-2
cluster can exist (two of them would have to cross, and crossing sticks are
crosslinked), so in practice one percolating cluster is kept.

The returned :class:`~femnet.network.model.Network` has ``box`` set,
``shift`` (m, 2) (segment vector = ``points[b] + shift * box - points[a]``),
no pinned node (``boundary`` all false: the bulk solver pins one node's
translations, the null mode of the periodic fluctuation), ``origin = -1``
and ``R = nan``.
"""

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order

from femnet.errors import FemnetError, NoSpanningClusterError
from femnet.network.density import q_from_L_over_lc, stiffness
from femnet.network.disc import MIN_SEGMENT, as_generator, check_positive
from femnet.frame.graph import component_labels, representatives
from femnet.network.model import Network
from femnet.network.sticks import deposit_box, find_crossings, measure_lc
from femnet.network.topology import build_topology

WRAP_MODES = ("both", "any")


def as_box(box, L=1.0):
    """``(Lx, Ly)`` float array from a scalar or pair; checks ``> 2 L``."""
    b = np.broadcast_to(np.asarray(box, dtype=float), (2,)).copy()
    if not np.all(np.isfinite(b)) or np.any(b <= 2 * L):
        raise FemnetError(f"periodic box sides must exceed 2 L = {2 * L:g} (got {b.tolist()})")
    return b


def minimum_image(d, box):
    return d - box * np.round(d / box)


def unwrap(xy, a, b, box):
    """Unwrapped positions and per-segment integer windings.

    ``xy`` (n, dim) positions in the box (dim 2 or 3), ``a, b`` (m,) segment
    ends whose true vector is the minimum image of ``xy[b] - xy[a]``.  Returns
    ``(u (n, dim), winding (m, dim) int, label (n,))``; ``u`` is continuous along
    a BFS tree of each connected component, ``winding`` is non-zero exactly on
    the segments that close a cycle with a net image shift.

    Vectorised: one BFS from a virtual root joined to one node of every
    component, then pointer jumping (``log2(depth)`` array passes) to sum the
    tree offsets.
    """
    n = len(xy)
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    label = component_labels(n, a, b)
    first = representatives(label)
    n_comp = len(first)
    rows = np.concatenate([a, np.full(n_comp, n)])
    cols = np.concatenate([b, first])
    G = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n + 1, n + 1)).tocsr()
    _, pred = breadth_first_order(G, n, directed=False, return_predecessors=True)
    anc = pred.copy()
    anc[n] = n
    off = np.zeros((n + 1, xy.shape[1]))
    inner = np.arange(n)[anc[:n] != n]
    off[inner] = minimum_image(xy[inner] - xy[anc[inner]], box)
    off[first] = xy[first]
    while np.any(anc != n):
        off = off + off[anc]
        anc = anc[anc]
    u = off[:n]
    v = minimum_image(xy[b] - xy[a], box)
    winding = np.round((u[a] + v - u[b]) / box).astype(np.int64)
    return u, winding, label


def wrapping_rank(winding, seg_label, n_comp):
    """(n_comp,) rank (0 to the dimension) of the integer winding lattice of every
    component, from the windings (m, 2) or (m, 3) of its segments (``seg_label``
    (m,) their components): the first nonzero winding ``w1``, then the first
    ``w2`` with ``w1 x w2 != 0``, then any ``w`` with ``(w1 x w2) . w != 0``
    (2D windings are padded with ``z = 0``)."""
    winding = np.asarray(winding)
    if winding.shape[1] == 2:
        winding = np.column_stack([winding, np.zeros(len(winding), winding.dtype)])
    rank = np.zeros(n_comp, np.int64)
    nz = np.any(winding != 0, axis=1)
    if not nz.any():
        return rank
    w, c = winding[nz], seg_label[nz]
    comps, idx = np.unique(c, return_index=True)
    rank[comps] = 1
    w1 = np.zeros((n_comp, 3), np.int64)
    w1[comps] = w[idx]
    cr = np.cross(w1[c], w)
    two = np.any(cr != 0, axis=1)
    if not two.any():
        return rank
    comps2, idx2 = np.unique(c[two], return_index=True)
    rank[comps2] = 2
    n12 = np.zeros((n_comp, 3), np.int64)
    n12[comps2] = cr[two][idx2]                                          # w1 x w2
    vol = np.einsum("ij,ij->i", n12[c], w)
    rank[np.unique(c[vol != 0])] = 3
    return rank


def _anchored_factory(xy, box, wrap, record):
    need = 2 if wrap == "both" else 1

    def anchored(lab, boundary, n_comp, seg, seg_f):
        if len(seg) == 0:
            record["rank"] = np.zeros(n_comp, np.int64)
            return np.zeros(n_comp, bool)
        _, winding, _ = unwrap(xy, seg[:, 0], seg[:, 1], box)
        rank = wrapping_rank(winding, lab[seg[:, 0]], n_comp)
        record["rank"] = rank
        return rank >= need
    return anchored


def make_periodic_network(L_over_lc, box, seed, l_b=None, lam=None, L=1.0, mu=1.0,
                          min_segment=MIN_SEGMENT, wrap="both"):
    """Generate one pruned periodic network keeping its wrapping cluster(s).

    Parameters
    ----------
    L_over_lc : float
        density as filament length over mean crosslink spacing.
    box : float or (2,) float
        box sides ``(Lx, Ly)`` in the unit of ``L`` (each > 2 L).
    seed : int, SeedSequence or Generator
    l_b, lam : float
        bending length or nonaffinity length (exactly one).
    min_segment : float
        contraction threshold in units of the requested ``l_c``.
    wrap : ``"both"`` | ``"any"``
        keep clusters wrapping in two independent directions (default) or in
        at least one (see module docstring).

    Returns
    -------
    Network

    Raises
    ------
    FemnetError
        when no cluster wraps (density below the percolation threshold, or an
        unlucky sample): such a network has no bulk moduli.
    """
    check_positive(L_over_lc=L_over_lc, L=L, mu=mu, l_b=l_b, lam=lam)
    if min_segment < 0:
        raise FemnetError("min_segment must be >= 0")
    if wrap not in WRAP_MODES:
        raise FemnetError(f"wrap must be one of {WRAP_MODES} (got {wrap!r})")
    box = as_box(box, L)
    rng = as_generator(seed)
    l_c_target = L / L_over_lc
    l_b, kappa, lam = stiffness(l_c_target, L=L, mu=mu, l_b=l_b, lam=lam)
    q = q_from_L_over_lc(L_over_lc)
    n = int(round(q * box[0] * box[1] / L ** 2))
    sticks = deposit_box(n, box, L, rng)
    cr = find_crossings(sticks)
    l_c = measure_lc(sticks, cr, np.ones(n, bool))
    record = {}
    empty = np.zeros(0)
    topo = build_topology(n, sticks.tangents, cr, empty.astype(np.int64), empty,
                          np.zeros((0, 2)), min_length=min_segment * l_c_target, box=box,
                          anchored=_anchored_factory(cr.xy, box, wrap, record))
    if len(topo["segments"]) == 0:
        best = int(record.get("rank", np.zeros(1, int)).max(initial=0))
        raise NoSpanningClusterError(
            f"no cluster wraps the periodic box in {'both directions' if wrap == 'both' else 'any direction'} "
            f"at L/l_c = {L_over_lc:g}, box = {box.tolist()} (best winding rank {best}): "
            "floppy, below the percolation threshold")
    used, fil = np.unique(topo["filament"], return_inverse=True)
    return Network(
        points=topo["points"], segments=topo["segments"], filament=fil.astype(np.int64),
        boundary=np.zeros(len(topo["points"]), bool), filament_angle=sticks.angles[used],
        L=float(L), mu=float(mu), l_b=l_b, kappa=kappa, l_c=l_c,
        L_over_lc=float(L_over_lc), lam=lam, R=np.nan,
        seed=seed if isinstance(seed, (int, np.integer)) else -1,
        shift=topo["shift"], box=box, n_contracted=topo["n_contracted"],
        min_segment=min_segment * l_c_target)


def periodic_lattice(n_lines, box, angles_deg=(0.0, 60.0, 120.0), offsets=None, l_b=1.0,
                     L=None, mu=1.0):
    """A regular periodic lattice of infinite straight filaments, built directly.

    ``n_lines`` (per family) equally spaced straight lines of each direction in
    ``angles_deg`` wrap the box.  Supported: square ``(0, 90)`` with ``box``
    ``(a n, a n)`` and triangular ``(0, 60, 120)`` with box ``(a n, a n sqrt3/2)``
    (all three families through every lattice node).  Used as a case with
    known moduli.  ``L`` (only used for bookkeeping) defaults to the box width.
    """
    box = np.asarray(box, dtype=float)
    kind = tuple(float(a) for a in angles_deg)
    n = int(n_lines)
    if kind == (0.0, 90.0):
        a = box[0] / n
        i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        idx = (i * n + j).ravel()
        pts = np.column_stack([(i * a).ravel(), (j * box[1] / n).ravel()])
        right = ((i + 1) % n * n + j).ravel()
        up = (i * n + (j + 1) % n).ravel()
        seg = np.concatenate([np.column_stack([idx, right]), np.column_stack([idx, up])])
        fil = np.concatenate([j.ravel(), n + i.ravel()])
        sh = np.concatenate([np.column_stack([(i == n - 1).ravel(), np.zeros(n * n, int)]),
                             np.column_stack([np.zeros(n * n, int), (j == n - 1).ravel()])])
        angles = np.concatenate([np.zeros(n), np.full(n, 0.5 * np.pi)])
    elif kind == (0.0, 60.0, 120.0):
        # nodes (i a + j a/2, j h), rows j = 0..n-1, h = a sqrt3/2; n even so rows close
        if n % 2:
            raise FemnetError("triangular lattice needs an even number of lines")
        a = box[0] / n
        h = box[1] / n
        i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        x = (i * a + 0.5 * a * j) % box[0]
        pts = np.column_stack([x.ravel(), (j * h).ravel()])

        def node(ii, jj):
            # lattice coordinates -> (node index, image shift)
            jj_w = jj % n
            sy = (jj - jj_w) // n
            # x of (ii, jj) unwrapped vs stored x of wrapped node
            xu = ii * a + 0.5 * a * jj
            iw = (ii + sy * (n // 2)) % n
            xs = (iw * a + 0.5 * a * jj_w) % box[0]
            sx = np.round((xu - xs) / box[0]).astype(int)
            return (iw * n + jj_w).ravel(), sx.ravel(), sy.ravel()

        base_idx, bx, by = node(i, j)
        segs, fils, shifts = [], [], []
        for k, (di, dj) in enumerate([(1, 0), (0, 1), (-1, 1)]):
            t_idx, tx, ty = node(i + di, j + dj)
            segs.append(np.column_stack([base_idx, t_idx]))
            shifts.append(np.column_stack([tx - bx, ty - by]))
            # filament label: lines of family k
            if k == 0:
                lab = j.ravel()
            elif k == 1:
                lab = ((i + 0 * j) % n).ravel()  # i fixed along (0,1) direction
            else:
                lab = ((i + j) % n).ravel()
            fils.append(k * n + lab)
        seg, fil, sh = np.concatenate(segs), np.concatenate(fils), np.concatenate(shifts)
        angles = np.repeat(np.deg2rad([0.0, 60.0, 120.0]), n)
    else:
        raise FemnetError("periodic_lattice supports angles (0, 90) and (0, 60, 120)")
    L = float(box[0]) if L is None else float(L)
    net = Network(points=pts, segments=seg.astype(np.int64), filament=fil.astype(np.int64),
                  boundary=np.zeros(len(pts), bool), filament_angle=angles, L=L, mu=float(mu),
                  l_b=float(l_b), kappa=float(mu) * float(l_b) ** 2, R=np.nan,
                  shift=sh.astype(np.int64), box=box)
    v = net.segment_vectors()
    t = np.column_stack([np.cos(angles[fil]), np.sin(angles[fil])])
    if np.max(np.abs(v[:, 0] * t[:, 1] - v[:, 1] * t[:, 0])) > 1e-9 * box.max() or np.any(np.einsum("ij,ij->i", v, t) <= 0):
        raise FemnetError("internal: lattice segments do not follow their filaments")
    return net
