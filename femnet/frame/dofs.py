"""Degree-of-freedom numbering of the frame.

Every node carries two translations, shared by every filament (fibre) through
it, unless a support fixes them.  Rotations belong to (filament, node)
incidences, and the crosslink kind of a node decides how they are shared:

``hinged`` (code 0, the paper's crosslink)
    one rotation per filament through the node: no moment is transmitted;
``welded`` (code 1)
    one rotation shared by every filament through the node;
``spring`` (code 2)
    one rotation per filament, plus a rotational spring
    ``1/2 k_theta (theta_i - theta_j)^2`` between every two of them.

A node on a single filament is a fibre node: the filament's rotation is
continuous through it whatever the kind.  A ``theta`` support clamps every
rotation at its node.  With ``midpoints=True`` every segment also gets an
explicit midpoint node with ``(ux, uy, th)``, the paper's discretisation,
used to verify condensation.

The model read here is anything with ``points`` (n, 2), ``segments`` (m, 2),
``filament`` (m,), ``fix`` (n, 3) bool (x, y, theta fixed) and ``joint`` (n,)
int8 crosslink codes plus ``k_theta`` (n,): a generated
:class:`~femnet.network.model.Network` (wall nodes fixed in x and y, every
crosslink hinged) and a user's :class:`~femnet.problem.model.Problem` alike.

Layout: translations first (``n_trans``, node by node, x before y), then
rotations, then midpoints.  ``elem`` is (m, 6) global dof of
``(ux, uy, th)_a, (ux, uy, th)_b``, -1 where the dof is fixed.
"""

from dataclasses import dataclass

import numpy as np

HINGED, WELDED, SPRING = 0, 1, 2
JOINT_KINDS = {"hinged": HINGED, "welded": WELDED, "spring": SPRING}


@dataclass(frozen=True)
class DofMap:
    n_dof: int
    n_trans: int
    n_rot: int
    trans: np.ndarray      #: (n, 2) translation dofs per node, -1 if fixed
    elem: np.ndarray       #: (m, 6) segment end dofs
    mid: np.ndarray | None = None  #: (m, 3) midpoint dofs (explicit model only)
    springs: np.ndarray | None = None   #: (s, 2) rotation dofs joined by a spring
    spring_k: np.ndarray | None = None  #: (s,) spring constants k_theta
    spring_node: np.ndarray | None = None  #: (s,) node of each spring

    @property
    def n_springs(self):
        return 0 if self.springs is None else len(self.springs)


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
    """Number the dofs of ``model``; ``pinned=False`` ignores every support
    (for null-space tests)."""
    n, m = len(model.points), len(model.segments)
    fix = np.asarray(model.fix, bool) if pinned else np.zeros((n, 3), bool)
    trans = np.full((n, 2), -1, dtype=np.int64)
    free_t = ~fix[:, :2]
    n_trans = int(free_t.sum())
    if np.array_equal(free_t[:, 0], free_t[:, 1]):           # whole nodes (generated networks)
        trans[free_t[:, 0]] = np.arange(n_trans).reshape(-1, 2)
    else:
        trans[free_t] = np.arange(n_trans)
    joint = np.asarray(model.joint)
    seg = model.segments
    jseg = joint[seg]
    key = model.filament[:, None] * n + seg                  # (m, 2) incidence keys
    welded = jseg == WELDED
    if welded.any():                                         # one key per welded node
        key = np.where(welded, (int(model.filament.max()) + 1) * n + seg, key)
    clamped = fix[:, 2][seg]
    if clamped.any():
        rot = np.full((m, 2), -1, dtype=np.int64)
        _, r = np.unique(key[~clamped], return_inverse=True)
        rot[~clamped] = r.ravel() + n_trans
    else:
        _, r = np.unique(key.ravel(), return_inverse=True)
        rot = r.reshape(m, 2) + n_trans
    n_rot = max(int(rot.max(initial=n_trans - 1)) - n_trans + 1, 0)
    a, b = seg.T
    elem = np.column_stack([trans[a], rot[:, 0], trans[b], rot[:, 1]])
    n_dof = n_trans + n_rot
    springs = spring_k = spring_node = None
    sp_inc = (jseg == SPRING) & (rot >= 0)
    if sp_inc.any():
        springs, spring_node = _spring_pairs(seg[sp_inc], rot[sp_inc])
        spring_k = np.asarray(model.k_theta, float)[spring_node]
    mid = None
    if midpoints:
        mid = n_dof + np.arange(3 * m).reshape(m, 3)
        n_dof += 3 * m
    return DofMap(n_dof, n_trans, n_rot, trans, elem, mid, springs, spring_k, spring_node)


def dof_nodes(model, dofs):
    """(n_dof,) node of every dof (midpoint dofs: node ``a`` of their segment).

    Used to map a mode or a residual back to the nodes it lives on.
    """
    out = np.full(dofs.n_dof, -1, dtype=np.int64)
    t = dofs.trans >= 0
    out[dofs.trans[t]] = np.nonzero(t)[0]
    seg = model.segments
    for c, end in ((2, 0), (5, 1)):
        ok = dofs.elem[:, c] >= 0
        out[dofs.elem[ok, c]] = seg[ok, end]
    if dofs.mid is not None:
        out[dofs.mid] = seg[:, :1]
    return out
