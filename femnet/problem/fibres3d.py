r"""3D problems from fibre traces: fibres closer than a capture distance are crosslinked.

Two straight pieces in 3D almost never intersect, so a 3D table
(:func:`~femnet.io.fibres.read_fibres` with ``dim=3``) is crosslinked
by proximity: every pair of straight pieces of different fibres whose
closest approach is at most ``capture`` (:func:`closest_approaches`) is
joined at ONE shared node placed at the midpoint of the two closest points,
inserted into both fibres' chains at their closest points' positions.  Each
fibre therefore bends by at most ``capture / 2`` to meet the other (a kink
of angle about ``capture / l`` for a piece of length ``l``): the rest shape
of the network is the traced one up to the capture distance, and the
crosslinked fibres touch exactly where they come closest.

As in 2D (:func:`~femnet.problem.fibres.problem_from_fibres`): a fibre lying
along another over its whole length (listed twice, or a shorter one on a
longer) is refused, fibres overlapping along part of their length are kept
and counted (``metadata["n_overlapping_fibre_pairs"]``; each pair crosslinked
once, at the closest points the proximity search gives), points closer
than ``VERTEX_TOL`` times the median straight piece are one point (a
crosslink at a polyline vertex moves that vertex to the crosslink, shared
endpoints and coincident crosslinks are one node), interior polyline
vertices stay fibre nodes, a fibre that would pass twice through one node
is refused, and unless ``keep_ends`` dangling ends and fibres with fewer
than two crosslinks are pruned (:func:`~femnet.problem.fibres.build_problem`).

Periodic tables (``box`` ``[Wx, Wy, Wz]``): the polylines are given
unwrapped (a fibre may leave the box; its straight pieces must be shorter
than half the box less ``capture``), closest approaches are taken between
minimum images, and every node sits in the box, each fibre meeting it
through its own image (the segments' periodic ``shift``).  Unless
``keep_ends``, only clusters that wrap the box in all three directions are
kept, as by the periodic generators.
"""

import numpy as np

from femnet.errors import FemnetError, arg
from femnet.network.periodic import minimum_image
from femnet.network.rods3d import closest_approach
from femnet.network.sticks import candidate_pairs
from femnet.network.topology import component_labels
from femnet.problem.fibres import (VERTEX_TOL, build_problem, check_fibres, check_piece_lengths,
                                   coincident_points, fibre_pieces, overlaps, refuse_double_visits, wrap)

def closest_approaches(centres, tangents, half, capture, exclude=None, box=None):
    """Pairs of straight pieces ``centres[i] + s t_i``, ``|s| <= half[i]``, that
    come within ``capture`` of each other (minimum image in a periodic
    ``box`` (3,), pieces shorter than half of it).

    Candidates from a k-d tree over the centres
    (:func:`~femnet.network.sticks.candidate_pairs`, radius
    ``2 max(half) + capture``), then the exact closest points
    (:func:`femnet.network.rods3d.closest_approach`, the 3D generators'
    own).  ``exclude`` (N,) labels: pairs with equal labels are skipped
    (pieces of one fibre).

    Returns ``(pairs (p, 2), s (p, 2), distance (p,))``: ``s`` the arc
    coordinates of the two closest points on their pieces.
    """
    c, t, h = (np.asarray(a, float) for a in (centres, tangents, half))
    reach = capture / (2.0 * float(h.max(initial=0.0))) if len(h) else 0.0
    pairs = candidate_pairs(wrap(c, box), h, box, reach=reach)
    if exclude is not None and len(pairs):
        pairs = pairs[exclude[pairs[:, 0]] != exclude[pairs[:, 1]]]
    i, j = pairs.T
    d = c[j] - c[i]
    si, sj, gap = closest_approach(d if box is None else minimum_image(d, box), t[i], h[i], t[j], h[j])
    dist = np.linalg.norm(gap, axis=1)
    near = dist <= capture
    return pairs[near], np.column_stack([si, sj])[near], dist[near]


def node_positions(root, vid, X, cid, mids, box=None):
    """(ntot, 3) node positions: the mean of a node's crosslink points
    ``mids`` (ids ``cid``), else one of its (coincident) vertices ``X`` (ids
    ``vid``); ``root`` (ntot,) the node of every id.  In a periodic ``box``
    the mean is taken over the minimum images about the node's first
    crosslink point and every position is wrapped into the box."""
    ntot = len(root)
    pos = np.zeros((ntot, 3))
    pos[root[vid]] = wrap(X, box)                               # coincident vertices: any one
    n_cross = np.bincount(root[cid], minlength=ntot)
    has = n_cross > 0
    ref = np.zeros((ntot, 3))
    if box is not None and len(cid):
        first = np.unique(root[cid], return_index=True)[1]
        ref[root[cid][first]] = mids[first]
    off = mids - ref[root[cid]]
    if box is not None:
        off = minimum_image(off, box)
    sums = np.column_stack([np.bincount(root[cid], off[:, c], minlength=ntot) for c in range(3)])
    pos[has] = ref[has] + sums[has] / n_cross[has, None]
    return wrap(pos, box)


def problem_from_fibres3d(polylines, capture, mu=1.0, kappa=None, kappa_t=None, joint="hinged",
                          k_theta=0.0, keep_ends=False, names=None, box=None):
    """Build a 3D :class:`~femnet.problem.model.Problem` from fibre polylines.

    Parameters
    ----------
    polylines : list of (k, 3) arrays, vertices of each fibre (unwrapped)
    capture : float > 0, fibres whose closest approach is at most this are
        crosslinked at the midpoint of their closest points (module docstring)
    box : (3,) or None, periodic box (module docstring)
    mu, kappa : fibre moduli; ``kappa`` None: ``mu (0.01 lbar)^2`` with
        ``lbar`` the mean fibre length (as in 2D)
    kappa_t : torsion modulus of every fibre; None: the default
        :data:`~femnet.frame.elements.KAPPA_T_RATIO` ``kappa``
    joint, k_theta : crosslink kind of every crosslink
    keep_ends : keep dangling ends and fibres with fewer than two crosslinks
    names : list of str or None, what messages call each fibre

    Raises
    ------
    FemnetError
        bad arguments (named), coincident vertices of a fibre, a fibre
        lying along another over its whole length, a fibre through one node
        twice, no load-carrying fibre.
    """
    if not (isinstance(capture, (int, float)) and np.isfinite(capture) and capture > 0):
        raise FemnetError(f"{arg('capture')}: expected a positive finite distance, got {capture!r}")
    if kappa_t is not None and not (np.isfinite(kappa_t) and kappa_t > 0):
        raise FemnetError(f"{arg('kappa_t')}: expected a positive finite number, got {kappa_t!r}")
    V, box = check_fibres(polylines, box, mu, kappa, dim=3)
    name = (lambda k: f"fibre {int(k)}") if names is None else (lambda k: names[int(k)])
    nv, voff, X, fib_v, jv, p_start, p0, _, vec, pf, plen, tol = fibre_pieces(V, name)
    check_piece_lengths(plen, pf, box, name, reach=float(capture))
    longest = float(np.bincount(pf, weights=plen).max())
    if capture >= longest:
        raise FemnetError(f"{arg('capture')}: {capture:g} is not shorter than the longest fibre "
                          f"({longest:.4g}): fibres are crosslinked where they come within it, so it "
                          f"must be well below their lengths")
    t = vec / plen[:, None]
    pairs, s, _ = closest_approaches(p0 + 0.5 * vec, t, 0.5 * plen, float(capture), exclude=pf, box=box)
    n_overlaps = overlaps(pairs, p0 + 0.5 * vec, t, 0.5 * plen, box, pf, plen, tol, name)
    closed = (nv > 3) & (np.linalg.norm(X[voff[1:] - 1] - X[voff[:-1]], axis=1) <= tol)
    nV, nC = len(X), len(pairs)
    vid = np.arange(nV)
    vid[voff[1:][closed] - 1] = voff[:-1][closed]
    sig = (s + 0.5 * plen[pairs]) / plen[pairs]                 # (p, 2) fraction along each piece
    ends = [p0[pairs[:, k]] + sig[:, k, None] * vec[pairs[:, k]] for k in (0, 1)]   # own images
    gap = ends[1] - ends[0] if box is None else minimum_image(ends[1] - ends[0], box)
    mids = ends[0] + 0.5 * gap                                  # the crosslink nodes
    cid = nV + np.arange(nC)
    inc_f, inc_pos, inc_id, merge = [fib_v], [jv.astype(float)], [vid], []
    inc_q = [X] + ends                   # each incidence's point in its own fibre's image
    for k in (0, 1):
        piece = pairs[:, k]
        at0, at1 = sig[:, k] <= VERTEX_TOL, sig[:, k] >= 1 - VERTEX_TOL
        vert = np.where(at0, p_start[piece], p_start[piece] + 1)
        at = at0 | at1                                          # at a vertex: that vertex moves there
        merge.append(np.column_stack([cid[at], vid[vert[at]]]))
        inc_f.append(pf[piece])
        inc_pos.append(jv[p_start[piece]] + sig[:, k])
        inc_id.append(cid)
    inc_f, inc_pos, inc_id = (np.concatenate(a) for a in (inc_f, inc_pos, inc_id))
    ntot = nV + nC
    # coincident points of different fibres are one node (shared endpoints, crosslinks
    # of three or more fibres at one point)
    coinc = coincident_points(np.concatenate([X, mids]), box, tol)
    point_fibre = np.concatenate([fib_v, np.full(nC, -1)])
    fa, fb = point_fibre[coinc].T
    coinc = np.concatenate([vid, cid])[coinc[(fa < 0) | (fa != fb)]]
    merge = np.concatenate(merge + [coinc])
    root = component_labels(ntot, *merge.T)
    pos = node_positions(root, vid, X, cid, mids, box)
    inc_q = np.concatenate(inc_q)
    order = np.lexsort((inc_pos, inc_f))
    f, node, q = inc_f[order], root[inc_id[order]], inc_q[order]
    keep = np.ones(len(f), bool)
    keep[1:] = (f[1:] != f[:-1]) | (node[1:] != node[:-1])     # repeated node: one incidence
    f, node, q = f[keep], node[keep], q[keep]
    # the node as each fibre meets it: in the box itself, or the image next to the fibre
    xy = pos[node] if box is None else q + minimum_image(pos[node] - q, box)
    refuse_double_visits(f, node, xy, closed, name)
    return build_problem(f, node, xy, closed, ntot, box, mu, kappa, joint, k_theta, keep_ends,
                         float(plen.sum() / len(V)),
                         {"capture": float(capture), "n_capture_pairs": nC,
                          "n_overlapping_fibre_pairs": n_overlaps,
                          "crosslink_placement": "midpoint of the closest points"},
                         kappa_t=kappa_t)
