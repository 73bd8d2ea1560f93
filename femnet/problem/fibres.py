r"""Problems from fibre traces: straight fibres, polylines, CT-FIRE output.

Fibres are polylines in unwrapped coordinates (a fibre may leave a periodic
box; its nodes are wrapped back).  Every crossing of two fibres becomes a
shared node, found by the generator's crossing finder
(:func:`~femnet.network.sticks.segment_crossings`, a k-d tree, minimum image
when periodic); a crossing exactly at a polyline vertex, or two fibres
sharing a vertex, gives one node.  Interior polyline vertices stay fibre
nodes (the fibre's rotation is continuous through them, so a kink in the
trace is a kink in the rest shape).  Unless ``keep_ends``, dangling ends
(beyond a fibre's first and last crosslink) are pruned, and then, repeatedly,
fibres with fewer than two crosslinks (they carry no load); in a periodic
box, clusters that do not wrap it in both directions are removed too (as the
periodic generator does: they float and carry no strain).  A polyline
whose last vertex equals its first is a closed fibre.

Input formats (:func:`read_fibres`):

* CSV with 4 columns ``x0,y0,x1,y1``: one straight fibre per row;
* CSV with 3 columns ``fibre,x,y``: polyline vertices in order, rows of a
  fibre contiguous;
* CT-FIRE's ``ctFIREout_*.mat`` (``data.Xa`` vertex coordinates, pixel
  column then row; ``data.Fa(i).v`` 1-based vertex lists of fibre ``i``).

A header row is skipped.  Fibres crossing themselves are not crosslinked.
"""

import csv
import os

import numpy as np

from femnet.errors import FemnetError
from femnet.frame.dofs import JOINT_KINDS
from femnet.network.sticks import segment_crossings
from femnet.network.topology import component_labels
from femnet.problem.model import Problem, node_fibre_pairs

#: a crossing closer than this fraction of a piece to its end is at the vertex
VERTEX_TOL = 1e-9


def _rows(path):
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except FileNotFoundError:
        raise FemnetError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FemnetError(f"{path}: cannot read as CSV text ({type(exc).__name__})") from None
    if not rows:
        raise FemnetError(f"{path}: empty fibre table")
    start = 0
    try:
        [float(c) for c in rows[0]]
    except ValueError:
        start = 1      # header
    return rows[start:], start


def read_fibres(path):
    """List of (k, 2) vertex arrays from a CSV table or a CT-FIRE ``.mat`` file."""
    path = os.fspath(path)
    if path.endswith(".mat"):
        return read_ctfire(path)
    rows, off = _rows(path)
    if not rows:
        raise FemnetError(f"{path}: no fibres (only a header)")
    ncol = len(rows[0])
    if ncol not in (3, 4):
        raise FemnetError(f"{path}: expected 4 columns (x0,y0,x1,y1) or 3 (fibre,x,y), got {ncol}")
    labels, vals = [], []
    for k, r in enumerate(rows):
        line = k + off + 1
        if len(r) != ncol:
            raise FemnetError(f"{path}: line {line}: expected {ncol} columns, got {len(r)}")
        try:
            v = [float(c) for c in (r if ncol == 4 else r[1:])]
        except ValueError:
            raise FemnetError(f"{path}: line {line}: not a number in {r}") from None
        if not np.all(np.isfinite(v)):
            raise FemnetError(f"{path}: line {line}: non-finite coordinate")
        vals.append(v)
        labels.append(r[0].strip() if ncol == 3 else k)
    vals = np.array(vals)
    if ncol == 4:
        return [v.reshape(2, 2) for v in vals]
    labels = np.array(labels)
    brk = np.concatenate([[True], labels[1:] != labels[:-1]])
    starts = np.nonzero(brk)[0]
    if len(np.unique(labels)) != len(starts):
        raise FemnetError(f"{path}: rows of a fibre must be contiguous (fibre {labels[starts][np.unique(labels[starts], return_counts=True)[1].argmax()]!s} appears twice)")
    out = np.split(vals, starts[1:])
    for lab, v in zip(labels[starts], out):
        if len(v) < 2:
            raise FemnetError(f"{path}: fibre {lab} has a single vertex")
    return out


def read_ctfire(path):
    """Fibres of a CT-FIRE result (``ctFIREout_*.mat``), in pixel coordinates."""
    import scipy.io
    try:
        m = scipy.io.loadmat(path, squeeze_me=True, struct_as_record=False)
    except FileNotFoundError:
        raise FemnetError(f"{path}: no such file") from None
    except Exception as exc:  # scipy raises many types for a foreign file
        raise FemnetError(f"{path}: not a MATLAB .mat file ({type(exc).__name__})") from None
    data = m.get("data")
    if data is None or not hasattr(data, "Xa") or not hasattr(data, "Fa"):
        raise FemnetError(f"{path}: no CT-FIRE 'data' struct with fields Xa and Fa")
    X = np.atleast_2d(np.asarray(data.Xa, float))
    if X.ndim != 2 or X.shape[1] < 2:
        raise FemnetError(f"{path}: data.Xa must be (vertices, 2 or 3), got {X.shape}")
    Fa = np.atleast_1d(data.Fa)
    out = []
    for i, f in enumerate(Fa):
        v = np.atleast_1d(np.asarray(getattr(f, "v", f.get("v") if isinstance(f, dict) else None)))
        if v.dtype == object or v.size < 2:
            raise FemnetError(f"{path}: data.Fa({i + 1}).v must list at least 2 vertices")
        v = v.astype(np.int64) - 1
        if v.min() < 0 or v.max() >= len(X):
            raise FemnetError(f"{path}: data.Fa({i + 1}).v: vertex out of range 1..{len(X)}")
        out.append(X[v, :2])
    if not out:
        raise FemnetError(f"{path}: no fibres in data.Fa")
    return out


def problem_from_fibres(polylines, box=None, mu=1.0, kappa=None, joint="hinged", k_theta=0.0,
                        keep_ends=False):
    """Build a :class:`~femnet.problem.model.Problem` from fibre polylines.

    Parameters
    ----------
    polylines : list of (k, 2) arrays, vertices of each fibre (unwrapped)
    box : (2,) or None, periodic box
    mu, kappa : fibre moduli; ``kappa`` None: ``mu (0.01 lbar)^2`` with
        ``lbar`` the mean fibre length (written into the problem, and said)
    joint, k_theta : crosslink kind of every crossing
    keep_ends : keep dangling ends and fibres with fewer than two crosslinks
    """
    box = None if box is None else np.asarray(box, float)
    V = [np.asarray(p, float).reshape(-1, 2) for p in polylines]
    if not V:
        raise FemnetError("no fibres")
    nv = np.array([len(v) for v in V])
    if np.any(nv < 2):
        raise FemnetError(f"fibre {int(np.argmin(nv))} has fewer than 2 vertices")
    closed = np.array([len(v) > 3 and np.array_equal(v[0], v[-1]) for v in V])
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
    plen = np.hypot(*vec.T)
    if np.any(plen <= 0):
        k = int(np.argmin(plen))
        raise FemnetError(f"fibre {pf[k]}: vertices {jv[p_start[k]]} and {jv[p_start[k]] + 1} coincide")
    if box is not None and np.any(plen >= 0.5 * box.min()):
        k = int(np.argmax(plen))
        raise FemnetError(f"fibre {pf[k]}: a straight piece of length {plen[k]:.4g} is not shorter "
                          f"than half the box ({0.5 * box.min():.4g}): split it into a polyline")
    t = vec / plen[:, None]
    centres = 0.5 * (p0 + p1)
    cr = segment_crossings(centres % box if box is not None else centres, t, 0.5 * plen, box,
                           exclude=pf)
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
    merge = np.concatenate(merge) if merge else np.zeros((0, 2), int)
    ntot = nV + nC
    root = component_labels(ntot, merge[:, 0], merge[:, 1])
    # closed fibres: the last vertex incidence stays last in the order
    order = np.lexsort((inc_pos, inc_f))
    f, node, xy = inc_f[order], root[inc_id[order]], inc_xy[order]
    keep = np.ones(len(f), bool)
    keep[1:] = (f[1:] != f[:-1]) | (node[1:] != node[:-1])     # repeated node: one incidence
    f, node, xy = f[keep], node[keep], xy[keep]
    if keep_ends:
        sel = np.ones(len(f), bool)
    else:
        alive = np.ones(len(V), bool)
        while True:     # drop fibres with < 2 crosslinks until none is left
            live = alive[f]
            pair = node_fibre_pairs(node[live], f[live])
            xl = np.bincount(pair[:, 0], minlength=ntot) >= 2
            n_xl = np.bincount(pair[:, 1], weights=xl[pair[:, 0]], minlength=len(V))
            dead = alive & (n_xl < 2)
            if not dead.any():
                break
            alive &= ~dead
        isx = xl[node] & alive[f]
        # trim open fibres to [first crosslink, last crosslink]
        idx = np.arange(len(f))
        first = np.full(len(V), len(f))
        lastx = np.full(len(V), -1)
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
                          "(--keep-ends keeps every fibre)")
    used, inv = np.unique(np.concatenate([a, b]), return_inverse=True)
    a, b = inv[:len(a)], inv[len(a):]
    pos = np.zeros((len(used), 2))
    pos[a] = xy[:-1][same]
    pos[b] = xy[1:][same]
    if box is not None:
        pos %= box
        shift = np.round((pos[a] + v - pos[b]) / box).astype(np.int64)
    n_dropped = 0
    if box is not None and not keep_ends:
        # like the periodic generator: only clusters wrapping the box in both
        # directions carry a macroscopic strain; finite ones float (floppy)
        from femnet.network.periodic import unwrap, wrapping_rank
        _, winding, lab = unwrap(pos, a, b, box)
        rank = wrapping_rank(winding, lab[a], lab.max() + 1)
        keep_seg = rank[lab[a]] == 2
        if not keep_seg.any():
            raise FemnetError("no cluster of fibres wraps the periodic box in both directions")
        n_dropped = int(len(np.unique(lab[a][~keep_seg])))
        a, b, seg_f, v, shift = a[keep_seg], b[keep_seg], seg_f[keep_seg], v[keep_seg], shift[keep_seg]
        used2, inv2 = np.unique(np.concatenate([a, b]), return_inverse=True)
        pos, a, b = pos[used2], inv2[:len(a)], inv2[len(a):]
    fibres_used, fib = np.unique(seg_f, return_inverse=True)
    counts = np.bincount(fib)
    lbar = float(np.mean([np.hypot(*np.diff(p, axis=0).T).sum() for p in V]))
    meta = {"source": "fibres", "n_input_fibres": len(V), "input_fibre": fibres_used.tolist(),
            "n_nonwrapping_clusters_removed": n_dropped}
    if kappa is None:
        kappa = mu * (0.01 * lbar) ** 2
        meta["kappa_default"] = f"mu (0.01 x mean fibre length {lbar:.6g})^2"
    nf, n = len(fibres_used), len(pos)
    return Problem(points=pos, segments=np.column_stack([a, b]).astype(np.int64),
                   filament=fib.astype(np.int64),
                   fibre_start=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
                   fibre_mu=np.full(nf, float(mu)), fibre_kappa=np.full(nf, float(kappa)),
                   joint=np.full(n, JOINT_KINDS[joint], np.int8), k_theta=np.full(n, float(k_theta)),
                   fix=np.zeros((n, 3), bool), prescribed=np.zeros((n, 2)), force=np.zeros((n, 2)),
                   box=box, shift=shift if box is not None else None,
                   closed=closed[fibres_used], metadata=meta)
