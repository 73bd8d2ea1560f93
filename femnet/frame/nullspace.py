"""Rigid-body modes of the frame: the near-null space for AMG.

A free frame moves rigidly in three ways: the two translations (every node
translation 1 in that direction, rotations 0) and the in-plane rotation
about the origin (translation dofs ``(-y, x)`` of their node, every rotation
dof 1).  Solvers take the modes as an array, never a network.
"""

import numpy as np


def rigid_body_modes(coords_trans, trans_dofs, rot_dofs, n_dof):
    """(n_dof, 3) rigid-body modes: x and y translation, rotation about 0.

    Parameters
    ----------
    coords_trans : (n, 2) positions of the nodes that carry translations
    trans_dofs : (n, 2) their (ux, uy) dof numbers
    rot_dofs : int array, every rotation dof (node and midpoint rotations)
    n_dof : int
    """
    B = np.zeros((n_dof, 3))
    tx, ty = np.asarray(trans_dofs).T
    x, y = np.asarray(coords_trans, dtype=float).T
    B[tx, 0] = 1.0
    B[ty, 1] = 1.0
    B[tx, 2], B[ty, 2] = -y, x
    B[rot_dofs, 2] = 1.0
    return B


def network_rigid_body_modes(net, dofs):
    """:func:`rigid_body_modes` of ``net`` numbered by ``dofs`` (pinned nodes left out)."""
    free = dofs.trans[:, 0] >= 0
    rot = np.arange(dofs.n_trans, dofs.n_trans + dofs.n_rot)
    if dofs.mid is not None:
        rot = np.concatenate([rot, dofs.mid[:, 2]])
    return rigid_body_modes(net.points[free], dofs.trans[free], rot, dofs.n_dof)
