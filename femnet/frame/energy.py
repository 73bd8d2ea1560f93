"""Post-processing of a frame solution: energies, rotations, midpoints.

Only computed when an output asks for them (the ensemble path evaluates
energies from element end values without forming anything global).
"""

import numpy as np

from femnet.frame.assembly import element_matrices
from femnet.frame.elements import local_stiffness, midpoint_local


def element_displacements(dofs_elem, x, imposed=None):
    """(e, 6) element end values from the global solution ``x``; fixed dofs are 0.

    ``imposed`` (element -> (6,)) is added: a dipole segment sees its origin
    end at the shifted image.
    """
    d = np.where(dofs_elem >= 0, x[np.maximum(dofs_elem, 0)], 0.0)
    if imposed:
        idx = np.fromiter(imposed.keys(), int)
        d[idx] += np.array(list(imposed.values()))
    return d


def segment_energies(net, dofs, x, load=None):
    """Per-segment ``(stretch (m,), bend (m,))`` energies.

    With explicit midpoints the two halves of a segment are summed.
    """
    _, T, l, edofs = element_matrices(net, dofs)
    d = element_displacements(edofs, x, load.imposed if load is not None else None)
    dl = np.einsum("eij,ej->ei", T, d)
    stretch = 0.5 * net.mu / l * (dl[:, 3] - dl[:, 0]) ** 2
    kl = local_stiffness(l, net.kappa, 0.0)
    bend = 0.5 * np.einsum("ei,eij,ej->e", dl, kl, dl)
    m = net.n_segments
    if len(stretch) != m:
        stretch, bend = stretch[:m] + stretch[m:], bend[:m] + bend[m:]
    return stretch, bend


def nodal_displacement(net, dofs, x):
    """(n, 2) node translations (pinned nodes 0)."""
    t = dofs.trans
    return np.where(t >= 0, x[np.maximum(t, 0)], 0.0)


def midpoint_displacement(net, dofs, x, load=None):
    """(m, 2) exact midpoint translations of every segment.

    With explicit midpoint dofs they are read off; otherwise recovered from the
    Hermite interpolant (identical, see the condensation test).  For a dipole
    the segment's own view of its ends is used (imposed shift included).
    """
    if dofs.mid is not None:
        return x[dofs.mid[:, :2]]
    _, T, l, edofs = element_matrices(net, dofs)
    d = element_displacements(edofs, x, load.imposed if load is not None else None)
    dl = np.einsum("eij,ej->ei", T, d)
    mid = midpoint_local(dl, l)
    t = T[:, 0, :2]
    nrm = T[:, 1, :2]
    return mid[:, :1] * t + mid[:, 1:2] * nrm
