"""Source crosslinks of a periodic network and their right-hand sides.

Sources are drawn uniformly, without replacement, among the network's
crosslinks that lie on exactly two filaments (nodes of contracted ultra-short
segments, on three or more, are not crosslinks in the paper's sense); the axis
``n`` of a source is one of its two filaments, each with probability 1/2.

Per source three right-hand sides (the disc ensembles' load cases,
:data:`femnet.ensemble.grid.LOADS`): a unit force along ``n`` and one along
``n`` rotated by +90 degrees (3D: along a direction perpendicular to ``n``
drawn from the source rng, :func:`perpendiculars`), each balanced by the equal and opposite force
spread evenly over all nodes (the periodic-problem convention: the net load
is zero, so it is orthogonal to the translation null space and the solution
with one pinned node, minus its mean translation, is exact), and the motor
step ``delta = 1`` on filament ``n``
(:func:`femnet.frame.loads.dipole_columns`), which is self-balanced.
"""

import numpy as np

from femnet.errors import FemnetError
from femnet.frame.loads import dipole_columns


def crosslinks_on_two_filaments(net):
    """(c,) nodes on exactly two filaments and (c, 2) those filaments (sorted)."""
    ends = np.concatenate([net.segments[:, 0], net.segments[:, 1]])
    fil = np.concatenate([net.filament, net.filament])
    pairs = np.unique(np.column_stack([ends, fil]), axis=0)               # (node, filament) incidences
    nodes, start, count = np.unique(pairs[:, 0], return_index=True, return_counts=True)
    two = count == 2
    return nodes[two], np.column_stack([pairs[start[two], 1], pairs[start[two] + 1, 1]])


def draw_sources(net, rng, n_sources):
    """``(nodes (S,), filaments (S,))``: sources and their axis filaments."""
    nodes, fils = crosslinks_on_two_filaments(net)
    if len(nodes) < n_sources:
        raise FemnetError(f"network has {len(nodes)} crosslinks, fewer than the {n_sources} sources asked for")
    pick = rng.choice(len(nodes), size=n_sources, replace=False)
    which = rng.integers(0, 2, size=n_sources)
    return nodes[pick], fils[pick, which]


def axes(net, filaments):
    """(S, dim) unit axes ``n`` of the source filaments (3D: ``filament_tangent``)."""
    if net.points.shape[1] == 3:
        return np.asarray(net.filament_tangent, dtype=float)[filaments]
    phi = net.filament_angle[filaments]
    return np.column_stack([np.cos(phi), np.sin(phi)])


def perpendiculars(n, rng):
    """(S, 3) unit vectors perpendicular to the unit axes ``n`` (S, 3), uniform
    in the plane normal to each: one standard-normal 3-vector per source from
    ``rng``, its part along ``n`` removed."""
    v = rng.standard_normal(n.shape)
    v -= np.sum(v * n, axis=1, keepdims=True) * n
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def force_columns(net, dofs, nodes, filaments, perp=None):
    """(n_dof, 2 S): unit forces along ``n`` (columns 0..S-1) and perpendicular
    (S..2S-1) at ``nodes``, each with the counter-force ``-f / n_nodes`` on every node.

    The perpendicular force is along ``n`` turned by +90 degrees (2D) or along
    ``perp`` (S, 3) unit vectors (3D, :func:`perpendiculars`).
    """
    n = axes(net, filaments)
    p = np.column_stack([-n[:, 1], n[:, 0]]) if perp is None else np.asarray(perp, float)
    f = np.concatenate([n, p])                                                 # (2S, dim)
    k = len(f)
    B = np.zeros((dofs.n_dof, k))
    free = dofs.trans[:, 0] >= 0
    for c in range(f.shape[1]):                       # the Cartesian components
        B[dofs.trans[free, c]] = -f[:, c] / net.n_nodes
        t = dofs.trans[np.concatenate([nodes, nodes]), c]
        ok = t >= 0
        np.add.at(B, (t[ok], np.arange(k)[ok]), f[ok, c])
    return B


def source_columns(net, dofs, system, nodes, filaments, dipole=True, perp=None):
    """All right-hand sides of a block of sources (3D: ``perp`` (S, 3) the
    directions of the perpendicular forces).

    Returns ``(B (n_dof, 3 S) or (n_dof, 2 S), dip)``: columns parallel forces,
    perpendicular forces, then (with ``dipole``) the motor steps; ``dip`` is
    ``(elems, cols, d0)`` of :func:`~femnet.frame.loads.dipole_columns` (cols
    counted from the first dipole column) or None.
    """
    Bf = force_columns(net, dofs, nodes, filaments, perp)
    if not dipole:
        return Bf, None
    Bd, elems, cols, d0 = dipole_columns(net, dofs, nodes, filaments, 1.0, system,
                                         directions=axes(net, filaments))
    return np.column_stack([Bf, Bd]), (elems, cols, d0)
