r"""Problems from fibre traces: straight fibres, polylines, CT-FIRE output.

Fibres are polylines in unwrapped coordinates (a fibre may leave a periodic
box; its nodes are wrapped back).  Every crossing of two fibres becomes a
shared node, found by the generator's crossing finder
(:func:`~femnet.network.sticks.segment_crossings`, a k-d tree, minimum image
when periodic); a fibre ending on another (up to rounding) crosses it there.
Points closer than ``VERTEX_TOL`` times the median straight piece are one
point: all crossings through one point (three or more fibres), a crossing
at a polyline vertex, a fibre ending on a crossing, and shared endpoints
give ONE node (found with a k-d tree; the count beyond the plain
crossing-at-a-vertex case is ``metadata["n_coincident_points_merged"]``).
Two vertices of the same fibre are never merged (a fibre touching itself is
no crosslink); a fibre that would pass twice through a node is refused.
A fibre lying along another over its whole length (listed twice) or
doubling back on itself (a closed fibre of two vertices among them) is
refused; fibres overlapping along part of their length are kept as given
(joined where their points coincide or they cross; counted in
``metadata["n_overlapping_fibre_pairs"]``).  Interior
polyline vertices stay fibre nodes (the fibre's rotation is continuous
through them, so a kink in the trace is a kink in the rest shape).  Unless
``keep_ends``, dangling ends (beyond a fibre's first and last crosslink)
are pruned, and then, repeatedly, fibres with fewer than two crosslinks
(they carry no load); in a periodic box, clusters that do not wrap it in
both directions are removed too (as the periodic generator does: they float
and carry no strain).  A polyline of four or more vertices whose last
vertex is its first is a closed fibre.

Fibre tables and CT-FIRE files are read by :mod:`femnet.io.fibres`; 3D
fibres are made into problems by :mod:`femnet.problem.fibres3d` (3D fibres do
not cross: fibres closer than a capture distance are crosslinked).  Fibres
crossing themselves are not crosslinked.
"""

from collections import namedtuple

import numpy as np

from femnet.errors import FemnetError, arg
from femnet.frame.dofs import JOINT_KINDS
from femnet.frame.graph import component_labels
from femnet.network.sticks import candidate_pairs, segment_crossings
from femnet.problem.model import Problem, node_fibre_pairs

#: a crossing closer than this fraction of a piece to its end is at the vertex; points
#: closer than this fraction of the median piece are one point
VERTEX_TOL = 1e-9
#: coordinates up to, and a median piece length from, these magnitudes: the k-d trees
#: square distances, which must neither overflow nor underflow (tolerance included)
SCALE_RANGE = (1e-140, 1e140)


Pieces = namedtuple("Pieces", "nv voff X fib_v jv p_start p0 p1 vec pf plen tol")


def fibre_pieces(V, name):
    """The straight pieces of the polylines ``V`` (list of (k, dim) arrays),
    checked: no coordinate beyond :data:`SCALE_RANGE`, no two consecutive
    vertices closer than ``tol``, a median piece above :data:`SCALE_RANGE`.

    Returns :class:`Pieces`: ``nv`` (nf,) vertices per fibre, ``voff`` (nf + 1,)
    their offsets in ``X`` (v, dim) (every vertex), ``fib_v``, ``jv`` (v,) the
    fibre of each vertex and its index along it; per piece (vertex ``j`` to
    ``j + 1`` of a fibre) ``p_start`` its first vertex, ``p0``, ``p1`` (p, dim)
    its ends, ``vec = p1 - p0``, ``pf`` its fibre, ``plen`` its length; ``tol``
    = :data:`VERTEX_TOL` times the median piece (points closer are one point).
    ``name(k)`` is what messages call fibre ``k``.
    """
    nv = np.array([len(v) for v in V])
    voff = np.concatenate([[0], np.cumsum(nv)])
    X = np.concatenate(V)
    fib_v = np.repeat(np.arange(len(V)), nv)
    jv = np.arange(len(X)) - voff[fib_v]                       # vertex index along its fibre
    # pieces: vertex j -> j + 1 of each fibre
    last = jv == nv[fib_v] - 1
    p_start = np.nonzero(~last)[0]
    p0, p1 = X[p_start], X[p_start + 1]
    pf = fib_v[p_start]
    vec = p1 - p0
    plen = np.hypot(*vec.T) if vec.shape[1] == 2 else np.linalg.norm(vec, axis=1)
    big = np.abs(X).max(axis=1) > SCALE_RANGE[1]
    if big.any():
        raise FemnetError(f"{name(fib_v[np.argmax(big)])}: a coordinate beyond {SCALE_RANGE[1]:g}: "
                          f"rescale the coordinates (squared distances must stay representable)")
    tol = VERTEX_TOL * float(np.median(plen))
    if np.any(plen <= tol):
        k = int(np.argmin(plen))
        raise FemnetError(f"{name(pf[k])}: vertices {jv[p_start[k]]} and {jv[p_start[k]] + 1} coincide")
    if np.median(plen) < SCALE_RANGE[0]:
        raise FemnetError(f"the median straight piece {np.median(plen):.3g} is below "
                          f"{SCALE_RANGE[0]:g}: rescale the coordinates (squared distances must "
                          f"stay representable)")
    return Pieces(nv, voff, X, fib_v, jv, p_start, p0, p1, vec, pf, plen, tol)


def problem_from_fibres(polylines, box=None, mu=1.0, kappa=None, joint="hinged", k_theta=0.0,
                        keep_ends=False, names=None):
    """Build a :class:`~femnet.problem.model.Problem` from fibre polylines.

    Parameters
    ----------
    polylines : list of (k, 2) arrays, vertices of each fibre (unwrapped)
    box : (2,) or None, periodic box
    mu, kappa : fibre moduli; ``kappa`` None: ``mu (0.01 lbar)^2`` with
        ``lbar`` the mean fibre length (written into the problem, and said;
        refused where it underflows or overflows)
    joint, k_theta : crosslink kind of every crossing
    keep_ends : keep dangling ends and fibres with fewer than two crosslinks
    names : list of str or None, what messages call each fibre (default
        ``fibre k``, counting from 0; `femnet.io.fibres.read_fibres` gives the file's names)

    Raises
    ------
    FemnetError
        bad arguments (named), coincident vertices of a fibre, overlapping
        fibres, a fibre through one node twice, no load-carrying fibre.
    """
    V, box = check_fibres(polylines, box, mu, kappa)
    name = (lambda k: f"fibre {int(k)}") if names is None else (lambda k: names[int(k)])
    nv, voff, X, fib_v, jv, p_start, p0, p1, vec, pf, plen, tol = fibre_pieces(V, name)
    check_piece_lengths(plen, pf, box, name)
    t = vec / plen[:, None]
    centres = 0.5 * (p0 + p1)
    wc = wrap(centres, box)
    pairs = candidate_pairs(wc, 0.5 * plen, box, reach=VERTEX_TOL)
    n_overlaps = overlaps(pairs, centres, t, 0.5 * plen, box, pf, plen, tol, name)
    closed = (nv > 3) & (np.hypot(*(X[voff[1:] - 1] - X[voff[:-1]]).T) <= tol)
    cr = segment_crossings(wc, t, 0.5 * plen, box, exclude=pf, reach=VERTEX_TOL, pairs=pairs)
    nV, nC = len(X), len(cr.pairs)
    # closed fibres: the last vertex is the first
    vid = np.arange(nV)
    vid[voff[1:][closed] - 1] = voff[:-1][closed]
    # incidences (fibre, position along it, node id, unwrapped xy)
    inc_f = [fib_v]
    inc_pos = [jv.astype(float)]
    inc_id = [vid]
    inc_xy = [X]
    merge = []
    for side in (0, 1):
        piece = cr.pairs[:, side]
        sig = (cr.s[:, side] + 0.5 * plen[piece]) / plen[piece]
        cid = nV + np.arange(nC)
        at0, at1 = sig <= VERTEX_TOL, sig >= 1 - VERTEX_TOL
        vert = np.where(at0, p_start[piece], p_start[piece] + 1)
        at = at0 | at1
        merge.append(np.column_stack([cid[at], vid[vert[at]]]))
        inc_f.append(pf[piece])
        inc_pos.append(jv[p_start[piece]] + np.clip(sig, 0.0, 1.0))
        inc_id.append(cid)
        inc_xy.append(p0[piece] + np.clip(sig, 0.0, 1.0)[:, None] * vec[piece])
    inc_f, inc_pos, inc_id, inc_xy = (np.concatenate(a) for a in (inc_f, inc_pos, inc_id, inc_xy))
    merge = np.concatenate(merge)
    ntot = nV + nC
    # coincident points of different fibres are one node: three or more fibres through
    # one point, a fibre ending on a crossing or on another's vertex, shared endpoints
    # (two vertices of one fibre stay apart: a fibre touching itself is no crosslink)
    coinc = coincident_points(np.concatenate([X, inc_xy[nV:nV + nC]]), box, tol)
    point_fibre = np.concatenate([fib_v, np.full(nC, -1)])     # crossings: -1
    fa, fb = point_fibre[coinc].T
    coinc = np.concatenate([vid, nV + np.arange(nC)])[coinc[(fa < 0) | (fa != fb)]]
    root = component_labels(ntot, *np.concatenate([merge, coinc]).T)
    n_merged = int(component_labels(ntot, *merge.T).max() - root.max())
    # closed fibres: the last vertex incidence stays last in the order
    order = np.lexsort((inc_pos, inc_f))
    f, node, xy = inc_f[order], root[inc_id[order]], inc_xy[order]
    keep = np.ones(len(f), bool)
    keep[1:] = (f[1:] != f[:-1]) | (node[1:] != node[:-1])     # repeated node: one incidence
    f, node, xy = f[keep], node[keep], xy[keep]
    refuse_double_visits(f, node, xy, closed, name)
    lbar = float(plen.sum() / len(V))          # mean fibre length
    return build_problem(f, node, xy, closed, ntot, box, mu, kappa, joint, k_theta, keep_ends, lbar,
                         {"n_coincident_points_merged": n_merged,
                          "n_overlapping_fibre_pairs": n_overlaps})


def build_problem(f, node, xy, closed, ntot, box, mu, kappa, joint, k_theta, keep_ends, lbar,
                  meta, kappa_t=None):
    """The :class:`~femnet.problem.model.Problem` of fibre incidences, 2D or 3D.

    ``f``, ``node`` (k,) the fibre and node of every incidence, in order
    along each fibre (fibre by fibre), ``xy`` (k, dim) its unwrapped
    position, ``closed`` (nf,) closed fibres, ``ntot`` the number of node
    ids; dangling ends and fibres with fewer than two crosslinks are pruned
    unless ``keep_ends`` (and, with a periodic ``box``, clusters that do not
    wrap it); ``kappa`` None: ``mu (0.01 lbar)^2``, ``lbar`` the mean fibre
    length.  ``meta`` is added to the problem's metadata after the counts
    made here; ``kappa_t`` None: the default
    torsion modulus (3D).
    """
    n_fibres = len(closed)
    if keep_ends:
        sel = np.ones(len(f), bool)
    else:
        alive = np.ones(n_fibres, bool)
        while True:     # drop fibres with < 2 crosslinks until none is left
            live = alive[f]
            pair = node_fibre_pairs(node[live], f[live])
            xl = np.bincount(pair[:, 0], minlength=ntot) >= 2
            n_xl = np.bincount(pair[:, 1], weights=xl[pair[:, 0]], minlength=n_fibres)
            dead = alive & (n_xl < 2)
            if not dead.any():
                break
            alive &= ~dead
        isx = xl[node] & alive[f]
        # trim open fibres to [first crosslink, last crosslink]
        idx = np.arange(len(f))
        first = np.full(n_fibres, len(f))
        lastx = np.full(n_fibres, -1)
        np.minimum.at(first, f[isx], idx[isx])
        np.maximum.at(lastx, f[isx], idx[isx])
        sel = alive[f] & (closed[f] | ((idx >= first[f]) & (idx <= lastx[f])))
    f, node, xy = f[sel], node[sel], xy[sel]
    same = f[1:] == f[:-1]
    a, b = node[:-1][same], node[1:][same]
    seg_f = f[:-1][same]
    v = (xy[1:] - xy[:-1])[same]
    if len(a) == 0:
        raise FemnetError("no fibre has two crosslinks: nothing carries load "
                          f"({arg('keep_ends')} keeps every fibre)")
    used, inv = np.unique(np.concatenate([a, b]), return_inverse=True)
    a, b = inv[:len(a)], inv[len(a):]
    pos = np.zeros((len(used), xy.shape[1]))
    pos[a] = xy[:-1][same]
    pos[b] = xy[1:][same]
    if box is not None:
        pos = wrap(pos, box)
        shift = np.round((pos[a] + v - pos[b]) / box).astype(np.int64)
    n_dropped = 0
    if box is not None and not keep_ends:
        # like the periodic generators: only clusters wrapping the box in every
        # direction carry a macroscopic strain; finite ones float (floppy)
        from femnet.network.periodic import unwrap, wrapping_rank
        _, winding, lab = unwrap(pos, a, b, box)
        rank = wrapping_rank(winding, lab[a], lab.max() + 1)
        keep_seg = rank[lab[a]] == len(box)
        if not keep_seg.any():
            raise FemnetError("no cluster of fibres wraps the periodic box in "
                              + ("both directions" if len(box) == 2 else "all three directions"))
        n_dropped = int(len(np.unique(lab[a][~keep_seg])))
        a, b, seg_f, v, shift = a[keep_seg], b[keep_seg], seg_f[keep_seg], v[keep_seg], shift[keep_seg]
        used2, inv2 = np.unique(np.concatenate([a, b]), return_inverse=True)
        pos, a, b = pos[used2], inv2[:len(a)], inv2[len(a):]
    fibres_used, fib = np.unique(seg_f, return_inverse=True)
    counts = np.bincount(fib)
    meta = {"source": "fibres", "n_input_fibres": n_fibres, "input_fibre": fibres_used.tolist(),
            "n_nonwrapping_clusters_removed": n_dropped, **meta}
    if kappa is None:
        kappa = mu * (0.01 * lbar) ** 2
        if not np.finfo(float).tiny <= kappa < np.inf:
            raise FemnetError(f"{arg('kappa')}: the default mu (0.01 x mean fibre length {lbar:.3g})^2 "
                              f"{'underflows' if kappa < 1 else 'overflows'} (= {kappa:.3g}): "
                              f"give kappa explicitly")
        meta["kappa_default"] = f"mu (0.01 x mean fibre length {lbar:.6g})^2"
    nf, (n, dim) = len(fibres_used), pos.shape
    return Problem(points=pos, segments=np.column_stack([a, b]).astype(np.int64),
                   filament=fib.astype(np.int64),
                   fibre_start=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
                   fibre_mu=np.full(nf, float(mu)), fibre_kappa=np.full(nf, float(kappa)),
                   joint=np.full(n, JOINT_KINDS[joint], np.int8), k_theta=np.full(n, float(k_theta)),
                   fix=np.zeros((n, dim + 1), bool), prescribed=np.zeros((n, dim)),
                   force=np.zeros((n, dim)), moment_value=np.zeros((0,) + (3,) * (dim == 3)),
                   box=box, shift=shift if box is not None else None,
                   closed=closed[fibres_used], metadata=meta,
                   fibre_kappa_t=None if kappa_t is None else np.full(nf, float(kappa_t)))


def check_piece_lengths(plen, pf, box, name, reach=0.0):
    """Refuse a straight piece (length ``plen``, fibre ``pf``) not shorter than
    half the periodic ``box`` less ``reach`` (the minimum image of its
    neighbours would be ambiguous); nothing to check without a box."""
    if box is None:
        return
    limit = 0.5 * box.min() - reach
    if np.any(plen >= limit):
        k = int(np.argmax(plen))
        raise FemnetError(f"{name(pf[k])}: a straight piece of length {plen[k]:.4g} is not shorter "
                          f"than half the box{' less the capture distance' if reach else ''} "
                          f"({limit:.4g}): split it into a polyline")


def check_fibres(polylines, box, mu, kappa, dim=2):
    """The polylines as (k, dim) float arrays and the box, checked: finite
    coordinates, at least two vertices, positive finite box sides and moduli."""
    def positive(v, name):
        a = np.asarray(v)
        if a.dtype.kind not in "iuf" or not np.all(np.isfinite(a) & (a > 0)):
            raise FemnetError(f"{name}: expected positive finite numbers, got {a.tolist()!r}")
    if box is not None:
        box = np.asarray(box, float)
        if box.shape != (dim,):
            sides = "two sides (Wx, Wy)" if dim == 2 else "three sides (Wx, Wy, Wz)"
            raise FemnetError(f"{arg('box')}: expected {sides}, got shape {box.shape}")
        positive(box, arg("box"))
    positive(mu, arg("mu"))
    if kappa is not None:
        positive(kappa, arg("kappa"))
    V = []
    for k, p in enumerate(polylines):
        try:
            v = np.asarray(p, float)
        except (TypeError, ValueError):
            raise FemnetError(f"polylines[{k}]: expected (k, {dim}) real coordinates") from None
        if v.ndim != 2 or v.shape[1] != dim:
            raise FemnetError(f"polylines[{k}]: expected (k, {dim}) coordinates, got shape {v.shape}")
        if len(v) < 2:
            raise FemnetError(f"fibre {k} has fewer than 2 vertices")
        V.append(v)
    if not V:
        raise FemnetError("no fibres")
    finite = np.isfinite(np.concatenate(V)).all(axis=1)
    if not finite.all():
        k = int(np.searchsorted(np.cumsum([len(v) for v in V]), np.argmin(finite), side="right"))
        raise FemnetError(f"polylines[{k}]: non-finite coordinate")
    return V, box


def wrap(xy, box):
    """Positions wrapped into ``[0, box)`` (``%`` alone gives ``box`` for tiny negatives)."""
    if box is None:
        return xy
    w = xy % box
    return np.where(w >= box, w - box, w)


def coincident_points(xy, box, tol):
    """(p, 2) index pairs of points closer than ``tol`` (minimum image)."""
    from scipy.spatial import cKDTree
    return cKDTree(wrap(xy, box), boxsize=box).query_pairs(tol, output_type="ndarray")


def _cross_norm(a, b):
    """(p,) ``|a x b|`` of 2D or 3D row vectors."""
    if a.shape[1] == 2:
        return np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    return np.linalg.norm(np.cross(a, b), axis=1)


def overlaps(pairs, centres, t, half, box, pf, plen, tol, name):
    """Among the candidate ``pairs``, pieces that lie on one line and share a
    stretch longer than ``tol`` (2D or 3D).

    Refused: a fibre doubling back on itself (a closed fibre of two vertices
    among them: its two segments coincide) and a fibre lying along another
    over its whole length (a fibre listed twice): merging it would silently
    change the model (one fibre less, or twice the stiffness), so the user
    decides.  Returns the number of partial overlaps between different
    fibres, which are kept as given (the fibres join only where their points
    coincide or they cross).
    """
    if len(pairs) == 0:
        return 0
    i, j = pairs.T
    d = centres[j] - centres[i]
    if box is not None:
        d -= box * np.round(d / box)
    sin = _cross_norm(t[i], t[j])
    off = _cross_norm(d, t[i])                                  # j's centre from i's line
    a = np.einsum("ij,ij->i", d, t[i])                          # ... and along it
    h = half[j] * np.abs(np.einsum("ij,ij->i", t[i], t[j]))
    shared = np.minimum(a + h, half[i]) - np.maximum(a - h, -half[i])
    hit = (off <= tol) & (half[j] * sin <= tol) & (shared > tol)
    i, j, a, shared = i[hit], j[hit], a[hit], shared[hit]
    fi, fj = pf[i], pf[j]

    def where(k):
        x = centres[i[k]] + np.clip(a[k], -half[i[k]], half[i[k]]) * t[i[k]]
        return f"over a length {shared[k]:.3g} near ({', '.join(f'{c:.6g}' for c in x)})"
    if np.any(fi == fj):
        k = int(np.argmax(fi == fj))
        raise FemnetError(f"{name(fi[k])} doubles back on itself {where(k)}: "
                          f"remove the doubled stretch")
    # a fibre covered over its whole length by another one
    lo, hi = np.minimum(fi, fj), np.maximum(fi, fj)
    fpair, inv = np.unique(np.column_stack([lo, hi]), axis=0, return_inverse=True)
    cover = np.bincount(inv.ravel(), weights=shared)
    flen = np.bincount(pf, weights=plen)
    dup = cover >= np.minimum(flen[fpair[:, 0]], flen[fpair[:, 1]]) - tol * np.bincount(inv.ravel())
    if dup.any():
        g = int(np.argmax(dup))
        short, other = sorted(fpair[g], key=lambda q: flen[q])
        raise FemnetError(f"{name(short)} lies along {name(other)} over its whole length "
                          f"(a fibre listed twice?): remove one of them")
    return len(fpair)


def refuse_double_visits(f, node, xy, closed, name):
    """Refuse a fibre that passes twice through one node (other than a closed
    fibre's return to its start): it would touch itself where other fibres meet."""
    is_last = np.concatenate([f[1:] != f[:-1], [True]])
    sel = ~(is_last & closed[f])
    order = np.lexsort((node[sel], f[sel]))
    fs, ns = f[sel][order], node[sel][order]
    dup = (fs[1:] == fs[:-1]) & (ns[1:] == ns[:-1])
    if dup.any():
        k = int(np.argmax(dup))
        at = ", ".join(f"{c:.6g}" for c in xy[sel][order][k])
        raise FemnetError(f"{name(fs[k])} passes twice through the point ({at}) "
                          f"where other fibres cross it: split it into two fibres there")
