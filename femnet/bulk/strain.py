r"""Macroscopic strain imposed through the periodic images (generalised Lees-Edwards), 2D and 3D.

The displacement of a periodic network under a homogeneous strain ``E``
(symmetric ``dim x dim``) is ``u(x) = E x + w(x)`` with a periodic
fluctuation ``w``.  Node translations carry ``w``; a segment ``a -> b`` with
vector ``v`` (periodic shift included, ``points[b] + shift * box -
points[a]``) then sees the relative end translation ``w_b - w_a + E v``: the
affine part enters as an *imposed* displacement ``d0`` of its ``b`` end, on
every segment (not only the image-crossing ones: ``E v`` is the relative
affine translation of the two ends of any segment), ``d0 = (0, 0, 0, (E v)_x, (E v)_y, 0)`` in 2D and
``d0 = (0, 0, 0, 0, 0, 0, (E v)_x, (E v)_y, (E v)_z, 0, 0, 0)`` in 3D
(element dof order of :mod:`femnet.frame.dofs`).  The element energy is
``1/2 (d + d0)^T K_e (d + d0)`` and the load on the fluctuation dofs is
``f = -sum_e K_e d0`` (the dipole mechanism of :mod:`femnet.frame.loads`).
Rotations (one per filament-node incidence) stay free dofs: the affine field
carries no rotation of its own.  Under periodicity the only null mode of the
translations is a global translation of ``w``; the bulk solver pins one node
of each cluster.  Simple shear ``[[0, g], [0, 0]]`` and pure shear
``g/2 [[0, 1], [1, 0]]`` differ by a rigid rotation, which the free
rotations absorb at zero energy, so the symmetric (Voigt) strains suffice.

Tied ends.  Where a segment end sits off its node (the ``end_offset``
translation ties of 3D capture crosslinks, :mod:`femnet.network.rods3d`),
``v`` is the segment vector, end to end: the affine part is evaluated at the
rod's own point and the tie shares only the fluctuation ``w``, i.e. the
displacement of a rod point ``p`` at a tie is ``E p + w(node)``.  This keeps
the strain objective (an antisymmetric ``E``, a rigid rotation, costs
nothing: every segment turns rigidly) and the affine field of straight rods
admissible, so ``C <= C_aff`` holds.  Imposing ``E`` on the node vectors
instead (the tie moving both rod points by the same *total* displacement)
makes the tie resist rotation: measured on random rods at ``L/l_c = 8``,
``D = 0.03 L``, ``lambda/L = 0.02`` it gave ``G/G_aff = 6.6`` (growing with
``kappa``), an artefact of the translation-only tie, not a modulus.

Voigt convention (both dimensions): the pairs :data:`VOIGT_PAIRS`, 2D
``(xx, yy, xy)``, 3D ``(xx, yy, zz, yz, xz, xy)``, with *engineering*
shears ``gamma_ij = 2 eps_ij``, so that ``t . E . t = p . e`` with
``p = (t_i t_j)`` over the pairs (:func:`strain_projection`) and the energy
per volume is ``1/2 e^T C e``.
"""

import numpy as np

from femnet.errors import FemnetError
from femnet.frame.assembly import element_system, scatter
from femnet.frame.dofs import rotation_components
from femnet.frame.loads import LoadCase

#: Voigt index pairs (i, j) of each dimension
VOIGT_PAIRS = {2: ((0, 0), (1, 1), (0, 1)),
               3: ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))}
#: Voigt labels of each dimension
VOIGT_LABELS = {d: tuple("xyz"[i] + "xyz"[j] for i, j in p) for d, p in VOIGT_PAIRS.items()}
VOIGT = VOIGT_LABELS[2]


def voigt_dim(n_voigt):
    """Dimension (2 or 3) of a Voigt vector of length ``n_voigt`` (3 or 6)."""
    for d, p in VOIGT_PAIRS.items():
        if len(p) == n_voigt:
            return d
    raise FemnetError(f"a Voigt strain has 3 (2D) or 6 (3D) components, not {n_voigt}")


def unit_strains(dim):
    """(n_voigt, dim, dim) the unit Voigt strains as symmetric tensors (shears ``1/2`` off-diagonal)."""
    pairs = VOIGT_PAIRS[dim]
    E = np.zeros((len(pairs), dim, dim))
    for k, (i, j) in enumerate(pairs):
        if i == j:
            E[k, i, i] = 1.0
        else:
            E[k, i, j] = E[k, j, i] = 0.5
    return E


#: the three unit Voigt strains of 2D as symmetric 2x2 tensors
UNIT_STRAINS = unit_strains(2)


def strain_tensor(e):
    """Symmetric ``dim x dim`` strain from a Voigt vector (3 components: 2D, 6: 3D; engineering shears)."""
    e = np.asarray(e, dtype=float)
    return np.einsum("k,kij->ij", e, unit_strains(voigt_dim(len(e))))


def strain_projection(t):
    """(m, n_voigt) rows ``p = (t_i t_j)`` over :data:`VOIGT_PAIRS` for (m, dim) unit ``t``:
    ``t . E . t = p . e`` for the Voigt strain ``e`` (engineering shears)."""
    t = np.asarray(t, dtype=float)
    return np.column_stack([t[:, i] * t[:, j] for i, j in VOIGT_PAIRS[t.shape[1]]])


def imposed_displacements(net, strains=None):
    """(k, m, 2 w) imposed end displacements ``d0`` of every segment for ``k`` strains.

    ``strains`` (k, dim, dim) (any, not only symmetric; default
    :func:`unit_strains`), ``w = dim + n_rot_comp`` dofs per segment end;
    ``d0[..., w:w + dim] = E v`` (the ``b`` end's translations), zero
    elsewhere, ``v = net.segment_vectors()`` (module docstring: with tied
    segment ends the affine part is taken at the ends themselves).
    """
    v = net.segment_vectors()
    dim = v.shape[1]
    w = dim + rotation_components(dim)
    E = unit_strains(dim) if strains is None else np.asarray(strains, dtype=float)
    E = E.reshape(-1, dim, dim)
    d0 = np.zeros((len(E), len(v), 2 * w))
    d0[:, :, w:w + dim] = np.einsum("kij,mj->kmi", E, v)
    return d0


def strain_rhs(K_e, edofs, d0, n_dof):
    """(n_dof, k) load vectors ``-sum_e K_e d0`` for (k, m, 2 w) imposed ``d0``
    (``K_e`` (e, 2 w, 2 w) with ``e >= m``: elements beyond the segments, e.g.
    rotational springs, get no imposed displacement)."""
    m = d0.shape[1]
    return scatter(edofs[:m], -np.einsum("eij,kej->eik", K_e[:m], d0), n_dof)


def strain_load(net, dofs, e):
    """A :class:`~femnet.frame.loads.LoadCase` for Voigt strain ``e`` (3 components
    in 2D, 6 in 3D).

    Works with :func:`femnet.frame.energy.segment_energies` (``imposed``
    holds every segment); the ensemble path uses the arrays directly.
    """
    system = element_system(net, dofs)
    K_e, edofs = system.Ke, system.edofs
    if dofs.mid is not None:
        raise ValueError("strain loads are implemented for condensed midpoints only")
    d0 = imposed_displacements(net, strain_tensor(e)[None])
    rhs = strain_rhs(K_e, edofs, d0, dofs.n_dof)[:, 0]
    return LoadCase("strain", rhs, np.zeros((net.n_nodes, dofs.dim)),
                    imposed=(np.arange(net.n_segments), d0[0]),
                    description=dict(load="strain", voigt=[float(x) for x in e]))
