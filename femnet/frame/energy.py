"""Post-processing of a frame solution: energies, translations, midpoints.

Only computed when an output asks for them.  Pass the :class:`ElementSystem`
already built for the solve (``system=``) so nothing is recomputed.
"""

import numpy as np

from femnet.frame.assembly import element_system
from femnet.frame.elements import midpoint_local


def imposed_arrays(imposed):
    """``(idx (k,), d0 (k, 6))`` from a load's ``imposed``: a dict element ->
    (6,) (a few elements, e.g. the dipole) or already a pair of arrays (every
    element, e.g. prescribed displacements or a macroscopic strain)."""
    if imposed is None or len(imposed) == 0:
        return np.zeros(0, np.int64), np.zeros((0, 6))
    if isinstance(imposed, dict):
        return np.fromiter(imposed.keys(), int), np.array(list(imposed.values()))
    idx, d0 = imposed
    return np.asarray(idx, np.int64), np.asarray(d0, float)


def element_displacements(dofs_elem, x, imposed=None):
    """(e, 6) element end values from the global solution ``x``; fixed dofs are 0.

    ``imposed`` (see :func:`imposed_arrays`) is added: a dipole segment sees
    its origin end at the shifted image, a supported node its prescribed
    displacement, a periodic image its affine displacement.
    """
    d = np.where(dofs_elem >= 0, x[np.maximum(dofs_elem, 0)], 0.0)
    idx, d0 = imposed_arrays(imposed)
    if len(idx):
        np.add.at(d, idx, d0)
    return d


def _element_values(net, dofs, x, load, system):
    system = system if system is not None else element_system(net, dofs)
    return system, element_displacements(system.edofs, x, load.imposed if load is not None else None)


def segment_energies(net, dofs, x, load=None, system=None):
    """Per-segment ``(stretch (m,), bend (m,))`` energies.

    ``1/2 k_r (F_r . d)^2`` summed over the stretching (r = 0) and bending
    (r = 1, 2) terms of :func:`~femnet.frame.elements.element_factors`, i.e.
    ``mu/(2l) (u_b - u_a)^2`` and ``kappa/(2 l^3) (S w)^T K_ref (S w)``.  With
    explicit midpoints the two halves of a segment are summed.
    """
    system, d = _element_values(net, dofs, x, load, system)
    return view_energies(system, d, net.n_segments, dofs.n_springs)


def view_energies(system, d, m, n_springs=0):
    """Per-segment ``(stretch (m,), bend (m,))`` from element views ``d`` (e, 6).

    The springs (the last ``n_springs`` elements) are left out; explicit
    midpoint halves (``2 m`` segment elements) are summed.
    """
    nb = len(d) - n_springs
    stretch, bend = stretch_bend(system.F[:nb], system.k[:nb], d[:nb])
    if nb != m:
        stretch, bend = stretch[:m] + stretch[m:], bend[:m] + bend[m:]
    return stretch, bend


def stretch_bend(F, k, d):
    """``(stretch, bend)`` energies ``1/2 k_r (F_r . d)^2`` of element views ``d``
    (e, 6) or (e, 6, c), for the rank-one factors ``F`` (e, 3, 6), ``k`` (e, 3):
    the term r = 0, and r = 1, 2 summed; each (e,) or (e, c)."""
    p = np.matmul(F, d if d.ndim == 3 else d[:, :, None])                  # (e, 3, c)
    p *= p
    p *= 0.5 * k[:, :, None]
    if d.ndim == 2:
        p = p[:, :, 0]
    return p[:, 0], p[:, 1] + p[:, 2]


def spring_energies(dofs, x):
    """(s,) energies ``1/2 k_theta (theta_i - theta_j)^2`` of the rotational springs."""
    if not dofs.n_springs:
        return np.zeros(0)
    dth = x[dofs.springs[:, 0]] - x[dofs.springs[:, 1]]
    return 0.5 * dofs.spring_k * dth ** 2


def nodal_displacement(net, dofs, x):
    """(n, 2) node translations (pinned nodes 0)."""
    t = dofs.trans
    return np.where(t >= 0, x[np.maximum(t, 0)], 0.0)


def midpoint_displacement(net, dofs, x, load=None, system=None):
    """(m, 2) exact midpoint translations of every segment.

    With explicit midpoint dofs they are read off; otherwise recovered from the
    Hermite interpolant (identical, see the condensation test).  For a dipole
    the segment's own view of its ends is used (imposed shift included).
    """
    if dofs.mid is not None:
        return x[dofs.mid[:, :2]]
    system, d = _element_values(net, dofs, x, load, system)
    t = system.t
    nrm = np.column_stack([-t[:, 1], t[:, 0]])
    dl = np.column_stack([(d[:, 0:2] * t).sum(1), (d[:, 0:2] * nrm).sum(1), d[:, 2],
                          (d[:, 3:5] * t).sum(1), (d[:, 3:5] * nrm).sum(1), d[:, 5]])
    mid = midpoint_local(dl, system.lengths)
    return mid[:, :1] * t + mid[:, 1:2] * nrm
