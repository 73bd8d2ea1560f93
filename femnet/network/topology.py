"""From crossings and wall points to load-bearing nodes and segments.

Every crossing and every wall point is a *constraint point* of the filaments
through it.  Pruning repeats until nothing changes: a filament with fewer than
two constraint points carries no load, so it is removed together with its
crossings (which may leave a neighbour with too few).  Dangling ends never
become segments: segments join consecutive constraint points only.  Segments
shorter than ``min_length`` are contracted to a point, the exact rigid-link
limit (``kappa/l^3`` and ``mu/l`` both diverge).  Finally connected clusters
not anchored to a wall point are removed (they would be floppy), as are
clusters with no free node.
"""

import numpy as np

from femnet.frame.graph import component_labels, contract_segments


def build_topology(n_fil, tangents, crossings, bnd_fil, bnd_s, bnd_xy,
                   min_length=0.0, box=None, anchored=None):
    """Prune and connect.

    Parameters
    ----------
    n_fil : int
    tangents : (n_fil, 2) float
    crossings : :class:`~femnet.network.sticks.Crossings`
    bnd_fil, bnd_s, bnd_xy : (b,), (b,), (b, 2)
        wall points (filament, arc coordinate, position).
    min_length : float
        contraction threshold.
    box : (2,) float or None
        periodic box.
    anchored : callable or None
        ``anchored(label, boundary, n_comp) -> (n_comp,) bool`` selects the
        clusters to keep; default keeps clusters containing a wall point.

    Returns
    -------
    dict with ``points`` (n, 2), ``boundary`` (n,), ``segments`` (m, 2),
    ``filament`` (m,), ``shift`` (m, 2) or None, ``crossing_node`` (k,) node
    of each crossing (-1 if pruned), ``n_contracted``.
    """
    k = len(crossings.pairs)
    nb = len(bnd_fil)
    # incidences: (filament, s, point); points 0..k-1 crossings, k.. wall points
    inc_f = np.concatenate([crossings.pairs[:, 0], crossings.pairs[:, 1], bnd_fil]).astype(np.int64)
    inc_s = np.concatenate([crossings.s[:, 0], crossings.s[:, 1], bnd_s])
    inc_p = np.concatenate([np.arange(k), np.arange(k), k + np.arange(nb)])
    xy = np.concatenate([crossings.xy, bnd_xy]).reshape(-1, 2)

    alive_fil = np.ones(n_fil, bool)
    alive_pt = np.ones(k + nb, bool)
    while True:
        live = alive_pt[inc_p] & alive_fil[inc_f]
        count = np.bincount(inc_f[live], minlength=n_fil)
        dead = alive_fil & (count < 2)
        if not dead.any():
            break
        alive_fil &= ~dead
        # a crossing needs both filaments, a wall point its one
        bad = ~alive_fil[inc_f]
        alive_pt[inc_p[bad]] = False

    live = alive_pt[inc_p] & alive_fil[inc_f]
    f, s, p = inc_f[live], inc_s[live], inc_p[live]
    order = np.lexsort((s, f))
    f, s, p = f[order], s[order], p[order]
    same = f[1:] == f[:-1]
    seg = np.column_stack([p[:-1][same], p[1:][same]])
    seg_f = f[:-1][same]
    seg_ds = (s[1:] - s[:-1])[same]
    boundary = np.zeros(k + nb, bool)
    boundary[k:] = True

    # contract ultra-short segments: union of their end points
    short = seg_ds < min_length
    rep = np.arange(k + nb)
    if short.any():
        rep, seg, keep = contract_segments(k + nb, seg, short)   # smallest point of each class
        np.logical_or.at(boundary, rep, boundary.copy())
        seg, seg_f, seg_ds = seg[keep], seg_f[keep], seg_ds[keep]
    # short segments plus any that collapsed with them (a cluster of near crossings)
    n_contracted = int(len(short) - len(seg))

    # clusters anchored to the wall
    used = np.zeros(k + nb, bool)
    used[seg.ravel()] = True
    lab = component_labels(k + nb, seg[:, 0], seg[:, 1])
    n_comp = lab.max() + 1 if len(lab) else 0
    if anchored is None:
        keep_comp = np.zeros(n_comp, bool)
        keep_comp[lab[used & boundary]] = True
        has_free = np.zeros(n_comp, bool)
        has_free[lab[used & ~boundary]] = True
        keep_comp &= has_free
    else:
        keep_comp = anchored(lab, boundary, n_comp, seg, seg_f)
    keep_pt = used & keep_comp[lab]
    keep_seg = keep_pt[seg[:, 0]]

    new_id = np.full(k + nb, -1)
    new_id[keep_pt] = np.arange(keep_pt.sum())
    seg, seg_f, seg_ds = new_id[seg[keep_seg]], seg_f[keep_seg], seg_ds[keep_seg]
    points = xy[keep_pt]
    shift = None
    if box is not None:
        v = seg_ds[:, None] * tangents[seg_f]
        shift = np.round((points[seg[:, 0]] + v - points[seg[:, 1]]) / box).astype(np.int64)
    crossing_node = new_id[rep[:k]] if k else np.zeros(0, int)
    # a crossing survives only if both its filaments still run through its node
    crossing_node = np.where(alive_pt[:k], crossing_node, -1)
    return dict(points=points, boundary=boundary[keep_pt], segments=seg.astype(np.int64),
                filament=seg_f.astype(np.int64), shift=shift,
                crossing_node=crossing_node, n_contracted=n_contracted)
