r"""Macroscopic strain imposed through the periodic images (generalised Lees-Edwards).

The displacement of a periodic network under a homogeneous strain ``E``
(symmetric 2x2) is ``u(x) = E x + w(x)`` with a periodic fluctuation ``w``.
Node translations carry ``w``; a segment ``a -> b`` with vector ``v``
(periodic shift included) then sees the relative end translation
``w_b - w_a + E v``: the affine part enters as an *imposed* displacement
``d0 = (0, 0, 0, (E v)_x, (E v)_y, 0)`` of its ``b`` end, on every segment.
The element energy is ``1/2 (d + d0)^T K_e (d + d0)`` and the load on the
fluctuation dofs is ``f = -sum_e K_e d0`` (the dipole mechanism of
:mod:`femnet.frame.loads`).  Rotations (one per filament-node incidence)
stay free dofs: the affine field carries no rotation of its own.  Under
periodicity the only null mode is a global translation of ``w``; the bulk
solver pins one node of each cluster.  Simple shear ``[[0, g], [0, 0]]`` and
pure shear ``g/2 [[0, 1], [1, 0]]`` differ by a rigid rotation, which the free
rotations absorb at zero energy, so the symmetric (Voigt) strains suffice.

Voigt order ``(xx, yy, xy)`` with engineering shear ``gamma = 2 eps_xy``.
"""

import numpy as np

from femnet.frame.assembly import element_system, scatter
from femnet.frame.loads import LoadCase

#: the three unit Voigt strains as symmetric 2x2 tensors
VOIGT = ("xx", "yy", "xy")
UNIT_STRAINS = np.array([[[1.0, 0.0], [0.0, 0.0]],
                         [[0.0, 0.0], [0.0, 1.0]],
                         [[0.0, 0.5], [0.5, 0.0]]])


def strain_tensor(e):
    """Symmetric 2x2 strain from Voigt ``(e_xx, e_yy, gamma)``."""
    e = np.asarray(e, dtype=float)
    return np.array([[e[0], 0.5 * e[2]], [0.5 * e[2], e[1]]])


def imposed_displacements(net, strains=UNIT_STRAINS):
    """(k, m, 6) imposed end displacements ``d0`` of every segment for ``k`` strains."""
    v = net.segment_vectors()
    E = np.asarray(strains, dtype=float).reshape(-1, 2, 2)
    d0 = np.zeros((len(E), len(v), 6))
    d0[:, :, 3:5] = np.einsum("kij,mj->kmi", E, v)
    return d0


def strain_rhs(K_e, edofs, d0, n_dof):
    """(n_dof, k) load vectors ``-sum_e K_e d0`` for (k, m, 6) imposed ``d0``."""
    return scatter(edofs, -np.einsum("eij,kej->eik", K_e, d0), n_dof)


def strain_load(net, dofs, e):
    """A :class:`~femnet.frame.loads.LoadCase` for Voigt strain ``e``.

    Works with :func:`femnet.frame.energy.segment_energies` (``imposed``
    holds every segment); the ensemble path uses the arrays directly.
    """
    system = element_system(net, dofs)
    K_e, edofs = system.Ke, system.edofs
    if dofs.mid is not None:
        raise ValueError("strain loads are implemented for condensed midpoints only")
    d0 = imposed_displacements(net, strain_tensor(e)[None])
    rhs = strain_rhs(K_e, edofs, d0, dofs.n_dof)[:, 0]
    return LoadCase("strain", rhs, np.zeros((net.n_nodes, 2)),
                    imposed=(np.arange(net.n_segments), d0[0]),
                    description=dict(load="strain", voigt=[float(x) for x in e]))
