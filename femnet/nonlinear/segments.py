r"""Segments split into several corotational elements (buckling between crosslinks).

A frame built from a network has one element per segment (crosslink to
crosslink).  The element of :mod:`femnet.nonlinear.corotational` bows and
buckles inside itself, but one cubic per segment resolves a segment's own
buckling only roughly (pinned-pinned at ``12 kappa / l^2 = 1.22 P_E``; a
segment held by its neighbours at the crosslinks, which buckles in a
clamped-like mode, not at all).  :func:`subdivide` splits segments into
``K`` equal elements joined at interior fibre nodes with their own ``(ux, uy,
theta)`` dofs, so the Euler load of a segment converges as ``K^-4``
(measured in tests/test_buckling.py and docs/nonlinear.md); :func:`map_state`
carries a state from one subdivision to another (new nodes on the old cubics).

Which segments get how many elements is decided along the path by
:class:`~femnet.nonlinear.refine.Refiner` (``segment_elements="auto"``); its
ingredients that are about segments alone live here: the compression
threshold :data:`AUTO_FORCE` (of the pinned Euler load ``pi^2 kappa / l^2``)
and the force ratios (:func:`force_ratio`), and the tension refinement of
``femnet shear``: :class:`TensionLayers` estimates, segment by segment, the
energy that equal elements overstate in a taut segment's bending boundary
layers (``sqrt(kappa / N)`` long at its crosslinks), and
:func:`tension_counts` gives the segments of the largest estimate more
elements (:data:`TENSION_COUNTS`) when the estimates sum to more than
:data:`TENSION_TOL` of the stored energy (docs/nonlinear.md, "Tension
refinement").  No element is shorter than :data:`MIN_ELEMENT` bending lengths
(:func:`max_elements`).

Numbering: the original dofs keep their numbers ``0 .. n_dof - 1``; the
interior nodes of segment ``i`` follow in segment order, three dofs each
``(ux, uy, theta)``.  :class:`Subdivision` maps element results back to the
original segments (``first`` / ``last`` sub-element of each, ``parent`` of
each sub-element).
"""

from dataclasses import dataclass

import numpy as np

from femnet.errors import FemnetError
from femnet.nonlinear.corotational import Frame, wrap_angle
from femnet.nonlinear.corotational3d import end_layout, frame_dim, frame_part

#: ``auto`` splits a segment (or a span of segments) whose compression reaches this
#: fraction of its pinned Euler load
AUTO_FORCE = 0.25
#: ``femnet shear`` files written before the tension refinement count a segment in one
#: element stretched to this multiple of its pinned Euler load as unresolved
AUTO_TENSION = 0.25
#: no element is shorter than this many bending lengths ``sqrt(kappa / mu)`` (:func:`max_elements`)
MIN_ELEMENT = 1.0
#: elements of a split segment in ``femnet shear`` (docs/nonlinear.md, convergence study:
#: at L/l_c = 15, lambda/L = 0.412 four elements are 1.0-1.3 % off the extrapolated
#: limit of the curve, six 0.5-0.6 %)
SHEAR_ELEMENTS = 6
#: the tension refinement (:func:`tension_counts`): segments in tension are split
#: further where the estimated excess energy of their bending boundary layers
#: (:class:`TensionLayers`) sums to more than this fraction of the network's stored energy
#: (``femnet shear``), or is more than this fraction of a segment's own layer energy
#: (``solve_nonlinear``) (docs/nonlinear.md, "Tension refinement")
TENSION_TOL = 1e-3
#: the refinement brings the estimated excess down to this fraction of the tolerance
#: (headroom: the tension grows with the strain, and each refinement costs a re-convergence)
TENSION_HEADROOM = 0.4
#: element counts the tension refinement chooses from
TENSION_COUNTS = (6, 8, 12, 16, 24, 32, 48, 64, 96, 128)


@dataclass
class Subdivision:
    """A frame with segments split into elements, and the map back.

    ``frame`` the refined :class:`Frame`; ``counts`` (m,) elements per original
    segment; ``parent`` (e,) original segment of each element; ``first``,
    ``last`` (m,) the element at the ``a`` and at the ``b`` end of each
    segment; ``n_dof0`` the original dofs (the refined ``x[:n_dof0]``).
    """

    frame: Frame
    counts: np.ndarray
    parent: np.ndarray
    first: np.ndarray
    last: np.ndarray
    n_dof0: int

    def segment_end_forces(self, fe):
        """(m, 2 w) forces on the original segment ends from element forces ``fe`` (e, 2 w)
        (``w`` = 3 in 2D, 6 in 3D)."""
        w = fe.shape[1] // 2
        return np.concatenate([fe[self.first, :w], fe[self.last, w:]], axis=1)

    def segment_sum(self, values):
        """(m,) per-segment sums of per-element ``values`` (energies)."""
        return np.bincount(self.parent, np.asarray(values, float), minlength=len(self.counts))

    def segment_mean(self, values):
        """(m,) per-segment means of per-element ``values``, weighted by reference length."""
        w = self.frame.l0
        return self.segment_sum(w * values) / self.segment_sum(w)


def force_ratio_scale(sub):
    """(m,) pinned Euler load ``pi^2 kappa / l^2`` of every original segment of ``sub``."""
    return np.pi ** 2 * sub.frame.kappa[sub.first] / (sub.frame.l0[sub.first] * sub.counts) ** 2


def force_ratio(sub, st):
    """(m,) axial force of each original segment over its pinned Euler load ``pi^2
    kappa / l^2`` (compression > 0) at the state ``st`` of the refined frame of the
    :class:`Subdivision` ``sub``."""
    return -sub.segment_mean(st.N) / force_ratio_scale(sub)


def tension_rotation_stiffness(s):
    """(m, 2) exact end-rotation stiffness ``(a, b)`` of a straight segment in
    tension, in units ``kappa / l``: end moments ``M_a = a t_a + b t_b`` for end
    rotations ``t_a, t_b`` against the chord (ends held on the chord), with ``s =
    l sqrt(N / kappa)`` (the stability functions of a tie: ``a = s (s cosh s -
    sinh s) / d``, ``b = s (sinh s - s) / d``, ``d = 2 - 2 cosh s + s sinh s``;
    ``a, b -> 4, 2`` as ``s -> 0``).  Written with ``exp(-s)`` so large ``s`` does
    not overflow."""
    s = np.asarray(s, dtype=float)
    small = s < 0.5                                  # the series (cancellation in d below)
    ss = np.where(small, 1.0, s)
    q = np.exp(-ss)
    c, sh = 1.0 + q * q, 1.0 - q * q                 # 2 cosh s / e^s, 2 sinh s / e^s
    d = 4.0 * q - 2.0 * c + ss * sh
    s2 = s * s
    a = np.where(small, 4.0 + s2 * (2.0 / 15.0 + s2 * (-11.0 / 6300.0 + s2 / 27000.0)), ss * (ss * c - sh) / d)
    b = np.where(small, 2.0 + s2 * (-1.0 / 30.0 + s2 * (13.0 / 12600.0 - s2 * 11.0 / 378000.0)),
                 ss * (sh - 2.0 * ss * q) / d)
    return np.column_stack([a, b])


def _element_matrix(se):
    """(m, 4, 4) transverse stiffness in ``(w_a, t_a, w_b, t_b)`` of a cubic element of
    unit length, ``kappa = 1``, tension ``se^2``: bending plus the consistent geometric
    stiffness, the small-rotation limit of the corotational element (its bow
    ``beta`` and chord rotation)."""
    kb = np.array([[12, 6, -12, 6], [6, 4, -6, 2], [-12, -6, 12, -6], [6, 2, -6, 4]], float)
    kg = np.array([[36, 3, -36, 3], [3, 4, -3, -1], [-36, -3, 36, -3], [3, -1, -3, 4]], float) / 30.0
    return kb + (np.asarray(se, float) ** 2)[:, None, None] * kg


def _join(A, B):
    """Two chains (m, 4, 4) joined end to start, the shared node condensed out."""
    M = np.zeros((len(A), 6, 6))
    M[:, :4, :4] += A
    M[:, 2:, 2:] += B
    e, i = [0, 1, 4, 5], [2, 3]
    Mei = M[:, e][:, :, i]
    return M[:, e][:, :, e] - Mei @ np.linalg.solve(M[:, i][:, :, i], np.swapaxes(Mei, 1, 2))


def chain_rotation_stiffness(counts, s):
    """(m, 2) end-rotation stiffness ``(a, b)`` (units ``kappa / l``, as
    :func:`tension_rotation_stiffness`) of a segment of ``counts`` equal cubic
    elements (:func:`_element_matrix`) in tension ``s = l sqrt(N / kappa)``: the
    chain's interior nodes condensed out (repeated doubling), the end
    displacements held on the chord.  One element: ``a = 4 + 2 s^2 / 15``."""
    counts = np.asarray(counts, np.int64)
    s = np.asarray(s, float)
    out = np.empty((len(s), 2))
    for K in np.unique(counts):
        i = np.flatnonzero(counts == K)
        power, chain = _element_matrix(s[i] / K), None
        k = int(K)
        while k:
            if k & 1:
                chain = power if chain is None else _join(chain, power)
            k >>= 1
            if k:
                power = _join(power, power)
        # the chain of K unit elements has length K: rotation stiffness in kappa / l
        out[i, 0], out[i, 1] = K * chain[:, 1, 1], K * chain[:, 1, 3]
    return out


class TensionLayers:
    """The bending boundary layers of the segments of a :class:`Subdivision` in
    tension at a state ``st`` of its frame, and the excess energy of their
    discretisation.

    A taut segment bends in boundary layers ``sqrt(kappa / N)`` long at its
    crosslinks, which equal elements longer than that stiffen.  :meth:`excess`
    estimates, per original segment, ``(1/2) (kappa / l) [da (t_a^2 + t_b^2) +
    2 db t_a t_b]``: ``(da, db)`` the end-rotation stiffness of ``counts`` elements
    (:func:`chain_rotation_stiffness`) less the exact one
    (:func:`tension_rotation_stiffness`), for the segment's mean axial force ``N``
    (``s = l sqrt(N / kappa)``) and its end rotations ``t_a, t_b`` against its
    current chord (3D: the rotation vectors taking the chord to the end tangents,
    the squares and product dot products: the two bending planes of an isotropic
    section add); 0 for a segment in compression or without bending stiffness.
    It is the linear theory of the layer (rotations small against the chord), and
    exact there; on stiffening networks it recovers 70-90 % of the energy's
    discretisation error (docs/nonlinear.md, "Tension refinement").
    """

    def __init__(self, sub, st):
        frame = sub.frame
        N = sub.segment_mean(st.N)
        kappa = frame.kappa[sub.first]
        l = frame.l0[sub.first] * sub.counts
        dim = frame_dim(frame)
        chord = np.zeros((len(sub.counts), dim))
        np.add.at(chord, sub.parent, st.v)
        self.m = len(sub.counts)
        self.taut = np.flatnonzero((N > 0) & (kappa > 0))        #: segments in tension
        t = self.taut
        self.s = l[t] * np.sqrt(N[t] / kappa[t])
        self.scale = 0.5 * kappa[t] / l[t]
        if dim == 2:
            v0 = frame.vectors[sub.first] * sub.counts[:, None]
            turn = np.arctan2(v0[:, 0] * chord[:, 1] - v0[:, 1] * chord[:, 0], np.einsum("ij,ij->i", v0, chord))
            ends = 0.5 * (st.d[sub.first, 2] + st.d[sub.last, 5])
            turn = ends - wrap_angle(ends - turn)       # the branch nearest the end rotations
            #: (len(taut), 1) end rotations against the chord (3D: (len(taut), 3) bending rotation vectors)
            self.ta = (st.d[sub.first[t], 2] - turn[t])[:, None]
            self.tb = (st.d[sub.last[t], 5] - turn[t])[:, None]
        else:       # the smallest rotation from the segment's chord to each end tangent
            c = chord[t] / np.linalg.norm(chord[t], axis=1)[:, None]
            self.ta, self.tb = (_bending_rotation(c, tan) for tan in (st.A["t"][sub.first[t]],
                                                                    st.B["t"][sub.last[t]]))
        self.exact = tension_rotation_stiffness(self.s)

    def excess(self, counts, which=None):
        """Estimated excess energy with ``counts`` elements: (m,) for ``counts`` (m,),
        or, with ``which`` (indices into :attr:`taut`), for those segments only
        (``counts`` one per index)."""
        i = np.arange(len(self.taut)) if which is None else np.asarray(which)
        c = np.asarray(counts, np.int64)
        d = chain_rotation_stiffness(c[self.taut] if which is None else c, self.s[i]) - self.exact[i]
        e = self.scale[i] * self._form(d, i)
        if which is not None:
            return e
        out = np.zeros(self.m)
        out[self.taut] = e
        return out

    def energy(self):
        """(len(taut),) the exact energy of each taut segment's end rotations, the tie's
        quadratic form ``(1/2) (kappa / l) [a (t_a^2 + t_b^2) + 2 b t_a t_b]``."""
        return self.scale * self._form(self.exact, slice(None))

    def _form(self, ab, i):
        """``a (t_a^2 + t_b^2) + 2 b t_a . t_b`` of the rows ``i`` for stiffnesses ``ab`` (k, 2)."""
        ta, tb = self.ta[i], self.tb[i]
        return ab[:, 0] * np.sum(ta * ta + tb * tb, axis=1) + 2.0 * ab[:, 1] * np.sum(ta * tb, axis=1)


def _bending_rotation(c, t):
    """(k, 3) rotation vectors of the smallest rotations taking the unit vectors ``c``
    to the unit vectors ``t``."""
    k = np.cross(c, t)
    sn = np.linalg.norm(k, axis=1)
    th = np.arctan2(sn, np.einsum("ij,ij->i", c, t))
    return k * np.where(sn > 0, th / np.where(sn > 0, sn, 1.0), 1.0)[:, None]


def max_elements(frame):
    """(m,) most elements a segment of ``frame`` is split into: none shorter than
    :data:`MIN_ELEMENT` times the bending length ``l_b = sqrt(kappa / mu)``.  A segment shorter than ``K l_b``
    has an Euler strain above ``pi^2 / K^2``; splitting it further adds no
    buckling it could reach and only worsens the conditioning (measured:
    L/l_c = 12, lambda/L = 0.191, 4 elements on every segment, the 1e-5 L
    segments of the network split into 2.5e-6 L elements: the scaled
    tangent's smallest eigenvalue 9e-15, and Newton fails in the first
    shear step).  A bar without bending stiffness is never split (its
    interior nodes would be free hinges)."""
    lb = MIN_ELEMENT * np.sqrt(frame.kappa / frame.mu)
    # a bar without bending (kappa = 0) stays one element: interior nodes would be hinges
    n = np.floor(frame.l0 / np.maximum(lb, 1e-300)).clip(1, 2 ** 20)
    return np.where(lb > 0, n, 1).astype(np.int64)


def segment_counts(frame, segment_elements=1):
    """(m,) elements per segment of ``frame`` (one element per segment): a fixed
    ``segment_elements`` (a positive integer; at most :func:`max_elements`);
    ``"auto"`` starts at one (:class:`~femnet.nonlinear.refine.Refiner` splits along the
    path)."""
    if isinstance(segment_elements, str) and segment_elements == "auto":
        return np.ones(len(frame.vectors), np.int64)
    if isinstance(segment_elements, (bool, np.bool_)) or not isinstance(segment_elements, (int, np.integer)) \
            or int(segment_elements) < 1:
        raise FemnetError(f"segment_elements must be a positive integer or 'auto' (got {segment_elements!r})")
    return np.minimum(int(segment_elements), max_elements(frame))


def subdivide(frame, counts):
    """:class:`Subdivision` of ``frame`` with ``counts[i]`` equal elements on segment ``i``.

    Interior nodes get free ``(ux, uy, theta)`` dofs (one rotation: the fibre
    is continuous); imposed end displacements stay at the original segment
    ends, dead loads and follower forces on the original dofs, springs unchanged.
    """
    counts = np.asarray(counts, dtype=np.int64).reshape(-1)
    m = len(frame.vectors)
    if counts.shape != (m,) or np.any(counts < 1):
        raise FemnetError("counts must give a positive number of elements for every segment")
    e = int(counts.sum())
    parent = np.repeat(np.arange(m), counts)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    last = first + counts - 1
    j = np.arange(e) - first[parent]                 # position of each element in its segment
    # interior node of element ``j`` of segment ``i`` at its ``a`` end: number (j - 1) + offset_i
    offset = np.concatenate([[0], np.cumsum(counts - 1)[:-1]])
    node_a = offset[parent] + j - 1
    node_b = node_a + 1
    n_int = int((counts - 1).sum())
    _, _, w = end_layout(frame_dim(frame))
    # interior node dofs, with a dummy row for the ends (replaced by the segment's own)
    idofs = frame.n_dof + w * np.arange(n_int + 1)[:, None] + np.arange(w)
    at_a, at_b = j == 0, j == counts[parent] - 1
    edofs = np.empty((e, 2 * w), np.int64)
    edofs[:, :w] = np.where(at_a[:, None], frame.edofs[parent, :w], idofs[np.maximum(node_a, 0)])
    edofs[:, w:] = np.where(at_b[:, None], frame.edofs[parent, w:], idofs[np.minimum(node_b, n_int)])
    d0 = np.zeros((e, 2 * w))
    d0[:, :w] = np.where(at_a[:, None], frame.d0[parent, :w], 0.0)
    d0[:, w:] = np.where(at_b[:, None], frame.d0[parent, w:], 0.0)
    n_dof = frame.n_dof + w * n_int
    f = np.concatenate([frame.f, np.zeros(w * n_int)])
    sub = frame_part(frame, parent, frame.vectors[parent] / counts[parent, None], edofs, n_dof, d0=d0, f=f,
                     follow=getattr(frame, "follow", None))
    return Subdivision(sub, counts, parent, first, last, frame.n_dof)


def map_state(old, new, x, lam):
    """Dofs of the :class:`Subdivision` ``new`` for the state ``(x, lam)`` of
    ``old`` (same original frame): original dofs as they are, every interior
    node of ``new`` placed on the deformed cubic of the ``old`` element it lies
    in (displacement ``u_a + xi (v - v0) + phi(xi) n``, rotation ``alpha +
    phi'``, with ``phi = l [t_a xi (1 - xi)^2 - t_b xi^2 (1 - xi)]`` on the
    current chord ``v`` of length ``l`` and normal ``n``; in 3D
    :meth:`~femnet.nonlinear.corotational3d.Frame3D.shape_at`).  Where the two
    subdivisions share a node this reproduces its values (to rounding)."""
    st = old.frame.state(x, lam)
    y = np.zeros(new.frame.n_dof)
    y[:new.n_dof0] = x[:old.n_dof0]
    inner = np.setdiff1d(np.arange(len(new.parent)), new.first)      # elements with an interior a end
    if not len(inner):
        return y
    seg = new.parent[inner]
    pos = (inner - new.first[seg]) / new.counts[seg]                  # fraction along the segment
    j = np.minimum((pos * old.counts[seg]).astype(np.int64), old.counts[seg] - 1)
    e = old.first[seg] + j                                             # old element holding the node
    xi = pos * old.counts[seg] - j
    if frame_dim(old.frame) == 3:
        u, psi = old.frame.shape_at(st, e, xi)
        y[new.frame.edofs[inner, 0:3]], y[new.frame.edofs[inner, 3:6]] = u, psi
        return y
    ta, tb, l = st.ta[e], st.tb[e], st.l[e]
    n = np.column_stack([-st.s[e], st.c[e]])
    phi = l * (ta * xi * (1 - xi) ** 2 - tb * xi ** 2 * (1 - xi))
    dphi = ta * (1 - xi) * (1 - 3 * xi) + tb * xi * (3 * xi - 2)
    u = st.d[e, 0:2] + xi[:, None] * (st.v[e] - old.frame.vectors[e]) + phi[:, None] * n
    theta = st.d[e, 2] - ta + dphi
    y[new.frame.edofs[inner, 0]], y[new.frame.edofs[inner, 1]] = u[:, 0], u[:, 1]
    y[new.frame.edofs[inner, 2]] = theta
    return y


def tension_counts(sub, st, tol, scope, cap):
    """Elements per segment of ``sub`` after the tension refinement at the state ``st``
    (:class:`TensionLayers`), or None where nothing needs it: the segments in tension
    whose estimated excess energy is too large get the fewest elements of
    :data:`TENSION_COUNTS` (at most ``cap`` (m,)) that bring it within its share of
    :data:`TENSION_HEADROOM` of the tolerance ``tol``.

    Too large: with ``scope="network"`` (``femnet shear``, whose quantities are sums
    over the network) where the estimates sum to more than ``tol`` of the stored
    energy; then the segments of the largest estimate, until the others sum to half
    the headroom, are refined to an equal share of the other half.  With
    ``"segment"`` where a segment's estimate exceeds ``tol`` of the exact energy of
    its own end rotations (:meth:`TensionLayers.energy`); it is refined to the
    headroom of that."""
    if scope not in ("network", "segment"):
        raise FemnetError(f"tension_scope must be 'network' or 'segment' (got {scope!r})")
    layers = TensionLayers(sub, st)
    seg = layers.taut
    cap = np.minimum(cap[seg], TENSION_COUNTS[-1])
    excess = layers.excess(sub.counts)[seg]
    excess[sub.counts[seg] >= cap] = 0.0                # nothing left to refine there
    if scope == "segment":
        own = layers.energy()
        todo = np.flatnonzero(excess > tol * own)
        share = TENSION_HEADROOM * tol * own[todo]
    else:
        s, b, _ = sub.frame.energies(st)
        W = float(s.sum() + b.sum())
        if not W > 0 or excess.sum() <= tol * W:
            return None
        # the largest excesses first, until the rest is within half the headroom; each
        # of those refined to within its share of the other half
        goal = 0.5 * TENSION_HEADROOM * tol * W
        order = np.argsort(-excess)
        rest = np.cumsum(excess[order][::-1])[::-1]     # rest[i]: excess of order[i:]
        n = int(np.argmax(np.append(rest, 0.0) <= goal))
        todo = order[:n]                                # indices into ``seg``
        share = np.full(n, goal / max(n, 1))
    if not len(todo):
        return None
    counts = sub.counts.copy()
    for K in TENSION_COUNTS:
        up = todo[sub.counts[seg[todo]] < K]
        counts[seg[up]] = np.minimum(K, cap[up])
        keep = (layers.excess(counts[seg[todo]], todo) > share) & (counts[seg[todo]] < cap[todo])
        todo, share = todo[keep], share[keep]
        if not len(todo):
            break
    return counts
