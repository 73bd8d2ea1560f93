"""Degree-of-freedom numbering of the frame, in 2D and in 3D.

The dimension ``dim`` is ``model.points.shape[1]`` (2 or 3).  Every node
carries ``dim`` translations, shared by every filament (fibre) through it,
unless a support fixes them.  Rotations belong to (filament, node)
incidences; an incidence carries ``n_rot_comp`` rotation components: 1 in 2D
(``th``, about z), 3 in 3D (the rotation vector ``(rx, ry, rz)``).  The
crosslink kind of a node decides how they are shared:

``hinged`` (code 0, the paper's crosslink; a ball joint in 3D)
    one rotation (vector) per filament through the node: no moment is
    transmitted;
``welded`` (code 1)
    one rotation (vector) shared by every filament through the node;
``spring`` (code 2)
    one rotation (vector) per filament, plus a rotational spring
    ``1/2 k_theta |theta_i - theta_j|^2`` between every two of them (in 3D
    one scalar spring per component and pair).

A node on a single filament is a fibre node: the filament's rotation is
continuous through it whatever the kind.  A ``theta`` support clamps every
rotation component of every filament at its node.  With ``midpoints=True``
every segment also gets an explicit midpoint node with one end's worth of
dofs, the paper's discretisation, used to verify condensation.

The model read here is anything with ``points`` (n, dim), ``segments`` (m, 2),
``filament`` (m,), ``fix`` (n, dim + 1) bool (the translations, then theta)
and ``joint`` (n,) int8 crosslink codes plus ``k_theta`` (n,): a generated
:class:`~femnet.network.model.Network` (wall nodes fixed in translation, every
crosslink hinged) and a user's :class:`~femnet.problem.model.Problem` alike.

Layout (``w = dim + n_rot_comp`` dofs per segment end: 3 in 2D, 6 in 3D):
translations first (``n_trans``, node by node, x before y before z), then
rotations (``n_rot``, incidence by incidence, the components of one
incidence consecutive), then midpoints.  ``trans`` is (n, dim); ``elem`` is
(m, 2 w) global dofs of ``(translations, rotations)_a, (translations,
rotations)_b``, i.e. ``(ux, uy, th)_a, (ux, uy, th)_b`` in 2D and
``(ux, uy, uz, rx, ry, rz)_a, (ux, uy, uz, rx, ry, rz)_b`` in 3D, -1 where
the dof is fixed; ``mid`` (m, w).
"""

from dataclasses import dataclass

import numpy as np

from femnet.errors import FemnetError

HINGED, WELDED, SPRING = 0, 1, 2
JOINT_KINDS = {"hinged": HINGED, "welded": WELDED, "spring": SPRING}


def rotation_components(dim):
    """Rotation components per incidence: 1 in 2D (about z), 3 in 3D."""
    return 1 if dim == 2 else 3


def model_dim(model):
    """Dimension of ``model``, the columns of its ``points``: 2 or 3.

    Raises :class:`FemnetError` for any other shape.
    """
    shape = np.shape(model.points)
    if len(shape) != 2 or shape[1] not in (2, 3):
        raise FemnetError(f"points must be (n, 2) or (n, 3), not {shape}")
    return shape[1]


@dataclass(frozen=True)
class DofMap:
    n_dof: int
    n_trans: int
    n_rot: int             #: rotation dofs (incidences times n_rot_comp)
    trans: np.ndarray      #: (n, dim) translation dofs per node, -1 if fixed
    elem: np.ndarray       #: (m, 2 end_width) segment end dofs
    mid: np.ndarray | None = None  #: (m, end_width) midpoint dofs (explicit model only)
    springs: np.ndarray | None = None   #: (s, 2) rotation dofs joined by a spring
    spring_k: np.ndarray | None = None  #: (s,) spring constants k_theta
    spring_node: np.ndarray | None = None  #: (s,) node of each spring
    dim: int = 2           #: 2 or 3

    @property
    def n_springs(self):
        return 0 if self.springs is None else len(self.springs)

    @property
    def n_rot_comp(self):
        """Rotation components per incidence: 1 (2D) or 3 (3D)."""
        return rotation_components(self.dim)

    @property
    def end_width(self):
        """Dofs per segment end: ``dim + n_rot_comp`` (3 in 2D, 6 in 3D)."""
        return self.dim + self.n_rot_comp

    def rotation_columns(self, end):
        """Columns of :attr:`elem` holding the rotation components of ``end`` (0: a, 1: b)."""
        return end * self.end_width + self.dim + np.arange(self.n_rot_comp)


def _spring_pairs(node, rot):
    """All pairs of distinct rotation dofs at the same node.

    ``node``, ``rot`` (k,) incidences; returns ``(pairs (s, 2), node (s,))``.
    Loops only over the offset within a node's group (the most fibres through
    one node), never over nodes.
    """
    key = np.unique(np.column_stack([node, rot]), axis=0)
    node, rot = key[:, 0], key[:, 1]
    _, start, count = np.unique(node, return_index=True, return_counts=True)
    pos = np.arange(len(node)) - np.repeat(start, count)
    size = np.repeat(count, count)
    pairs, where = [], []
    for d in range(1, int(count.max(initial=1))):
        i = np.nonzero(pos + d < size)[0]
        pairs.append(np.column_stack([rot[i], rot[i + d]]))
        where.append(node[i])
    if not pairs:
        return np.zeros((0, 2), np.int64), np.zeros(0, np.int64)
    return np.concatenate(pairs), np.concatenate(where)


def make_dofs(model, pinned=True, midpoints=False):
    """Number the dofs of ``model`` (2D or 3D, from ``points``); ``pinned=False``
    ignores every support (for null-space tests)."""
    dim = model_dim(model)
    nr = rotation_components(dim)
    n, m = len(model.points), len(model.segments)
    fix = np.asarray(model.fix, bool) if pinned else np.zeros((n, dim + 1), bool)
    if fix.shape != (n, dim + 1):
        raise FemnetError(f"fix must be (n, {dim + 1}) for {dim}D points, not {fix.shape}")
    trans = np.full((n, dim), -1, dtype=np.int64)
    free_t = ~fix[:, :dim]
    n_trans = int(free_t.sum())
    if (free_t == free_t[:, :1]).all():                      # whole nodes (generated networks)
        trans[free_t[:, 0]] = np.arange(n_trans).reshape(-1, dim)
    else:
        trans[free_t] = np.arange(n_trans)
    joint = np.asarray(model.joint)
    seg = model.segments
    jseg = joint[seg]
    key = model.filament[:, None] * n + seg                  # (m, 2) incidence keys
    welded = jseg == WELDED
    if welded.any():                                         # one key per welded node
        key = np.where(welded, (int(model.filament.max()) + 1) * n + seg, key)
    clamped = fix[:, dim][seg]
    if clamped.any():                                        # (m, 2) rotation slot per end
        slot = np.full((m, 2), -1, dtype=np.int64)
        _, r = np.unique(key[~clamped], return_inverse=True)
        slot[~clamped] = r.ravel()
    else:
        _, r = np.unique(key.ravel(), return_inverse=True)
        slot = r.reshape(m, 2)
    n_rot = nr * (int(slot.max(initial=-1)) + 1)
    rot = np.where(slot[..., None] >= 0, n_trans + nr * slot[..., None] + np.arange(nr), -1)
    a, b = seg.T
    elem = np.column_stack([trans[a], rot[:, 0], trans[b], rot[:, 1]])
    n_dof = n_trans + n_rot
    springs = spring_k = spring_node = None
    sp_inc = (jseg == SPRING) & (slot >= 0)
    if sp_inc.any():
        pairs, where = _spring_pairs(seg[sp_inc], rot[sp_inc][:, 0])
        springs = (pairs[:, None, :] + np.arange(nr)[None, :, None]).reshape(-1, 2)
        spring_node = np.repeat(where, nr)
        spring_k = np.asarray(model.k_theta, float)[spring_node]
    mid = None
    if midpoints:
        mid = n_dof + np.arange((dim + nr) * m).reshape(m, dim + nr)
        n_dof += (dim + nr) * m
    return DofMap(n_dof, n_trans, n_rot, trans, elem, mid, springs, spring_k, spring_node, dim)


def dof_nodes(model, dofs):
    """(n_dof,) node of every dof (midpoint dofs: node ``a`` of their segment).

    Used to map a mode or a residual back to the nodes it lives on.
    """
    out = np.full(dofs.n_dof, -1, dtype=np.int64)
    t = dofs.trans >= 0
    out[dofs.trans[t]] = np.nonzero(t)[0]
    seg = model.segments
    for end in (0, 1):
        r = dofs.elem[:, dofs.rotation_columns(end)]
        ok = r >= 0
        out[r[ok]] = np.broadcast_to(seg[:, end:end + 1], r.shape)[ok]
    if dofs.mid is not None:
        out[dofs.mid] = seg[:, :1]
    return out
