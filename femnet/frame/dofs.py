"""Degree-of-freedom numbering of the hinged frame.

Free (non-pinned) nodes carry two translations, shared by every filament
through them.  Each (filament, node) incidence carries its own rotation, so
crosslinks are hinges.  Pinned wall nodes keep their rotation free.
With ``midpoints=True`` every segment also gets an explicit midpoint node
with ``(ux, uy, th)``, the paper's discretisation, used to verify condensation.

Layout: translations first (``2 * n_free``), then rotations, then midpoints.
``elem`` is (m, 6) global dof of ``(ux, uy, th)_a, (ux, uy, th)_b``, -1 where
the dof is fixed (pinned translation).
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DofMap:
    n_dof: int
    n_trans: int
    n_rot: int
    trans: np.ndarray      #: (n, 2) translation dofs per node, -1 if pinned
    elem: np.ndarray       #: (m, 6) segment end dofs
    mid: np.ndarray | None = None  #: (m, 3) midpoint dofs (explicit model only)


def make_dofs(net, pinned=True, midpoints=False):
    """Number the dofs of ``net``; ``pinned=False`` frees the wall (for null-space tests)."""
    n, m = net.n_nodes, net.n_segments
    free = ~net.boundary if pinned else np.ones(n, bool)
    trans = np.full((n, 2), -1, dtype=np.int64)
    n_free = int(free.sum())
    trans[free] = np.arange(2 * n_free).reshape(-1, 2)
    key = net.filament[:, None] * n + net.segments          # (m, 2) incidence keys
    _, rot = np.unique(key.ravel(), return_inverse=True)
    rot = rot.reshape(m, 2) + 2 * n_free
    n_rot = int(rot.max() - 2 * n_free + 1) if m else 0
    a, b = net.segments.T
    elem = np.column_stack([trans[a], rot[:, 0], trans[b], rot[:, 1]])
    n_dof = 2 * n_free + n_rot
    mid = None
    if midpoints:
        mid = n_dof + np.arange(3 * m).reshape(m, 3)
        n_dof += 3 * m
    return DofMap(n_dof, 2 * n_free, n_rot, trans, elem, mid)
