r"""Element matrices of the beam-plus-bar segment.

The reference matrices are integrated once with scikit-fem on the unit
interval (``ElementLineHermite`` for bending, ``ElementLineP1`` for the bar)
and scaled by the segment length ``l``:

.. math::

    K_b(l) = \frac{\kappa}{l^3} S K_b^{ref} S, \quad S = \mathrm{diag}(1, l, 1, l),
    \qquad K_a(l) = \frac{\mu}{l} K_a^{ref},

with local degrees of freedom ``(w_a, theta_a, w_b, theta_b)`` (transverse
displacement and rotation, ``theta = dw/ds``) and ``(u_a, u_b)`` (axial).
Assembling each segment through scikit-fem would be ~30x slower; scaling the
reference is exact because the map from [0, 1] to a segment is affine.

For speed each element matrix is stored as three rank-one terms,
:math:`K_e = \sum_r k_r F_r F_r^T`: one axial (stretching) and two bending
terms, from the eigen-decomposition of the scikit-fem reference matrices
(``K_b^{ref}`` has eigenvalues 30 and 2 besides its two rigid-body zeros).
Energies are then ``1/2 k_r (F_r . d)^2`` and products ``K x`` need no 6x6
blocks at all.

The segment carries no distributed load, so the cubic Hermite interpolant is
the exact beam deflection between its nodes: a midpoint node adds nothing and
is condensed out (:func:`midpoint_local` recovers it).

In 3D (vectors with three columns) the segment is an axial bar, a
St-Venant torsion bar and an Euler-Bernoulli beam bending in two planes with
an isotropic section (bending modulus ``kappa`` in both):

.. math::

    E = \frac{\mu}{2} \int u'^2 + \frac{\kappa_t}{2} \int \phi'^2
      + \frac{\kappa}{2} \int (w_1''^2 + w_2''^2),

12 dofs ``(ux, uy, uz, rx, ry, rz)_a, (ux, uy, uz, rx, ry, rz)_b`` (small
rotation vectors).  In the local frame ``(t, e1, e2)`` (``t`` the tangent,
``e1``, ``e2`` any right-handed perpendicular pair, :func:`local_frames`)
``u = t . U``, ``w_i = e_i . U``, the twist ``phi = t . Theta`` and the
slopes ``w_1' = e2 . Theta``, ``w_2' = -e1 . Theta`` (a rotation about
``t x e`` turns ``t`` towards ``e``).  Each plane is the 2D beam, torsion is a
second bar (``kappa_t / l``), so the same reference eigenpairs give six
rank-one terms: r = 0 stretching, 1-2 bending towards ``e1``, 3-4 bending
towards ``e2``, 5 twist (:data:`TERMS`).  The two bending planes have equal
moduli, so ``K_e`` is the same for every choice of ``e1``, ``e2``.  The
torsion modulus defaults to :data:`KAPPA_T_RATIO` ``kappa``.
"""

from functools import lru_cache

import numpy as np

#: default ``kappa_t / kappa`` (torsion over bending modulus, GJ / EI): a solid
#: rod of isotropic incompressible material has ``GJ = EI / (1 + nu)`` with
#: Poisson's ratio ``nu = 1/2`` (``G = E / (2 (1 + nu))``, ``J = 2 I``)
KAPPA_T_RATIO = 1 / (1 + 0.5)



def torsion_modulus(kappa, kappa_t=None):
    """The torsion modulus ``kappa_t`` (scalar or (m,)), or where it is None the
    default :data:`KAPPA_T_RATIO` ``kappa``: the one place that default is applied."""
    return KAPPA_T_RATIO * np.asarray(kappa, float) if kappa_t is None else kappa_t


#: rank-one terms of each kind per dimension (slices of the factors' axis 1)
TERMS = {2: dict(stretch=slice(0, 1), bend=slice(1, 3), twist=slice(3, 3)),
         3: dict(stretch=slice(0, 1), bend=slice(1, 5), twist=slice(5, 6))}
#: rank-one terms per element
N_TERMS = {2: 3, 3: 6}


@lru_cache(maxsize=1)
def reference_matrices():
    """``(Kb_ref (4, 4), Ka_ref (2, 2))`` integrated with scikit-fem on [0, 1]."""
    from skfem import Basis, BilinearForm, ElementLineHermite, ElementLineP1, MeshLine
    from skfem.helpers import dd, dot, grad

    mesh = MeshLine(np.array([0.0, 1.0]))

    @BilinearForm
    def bending(u, v, w):
        return dd(u)[0, 0] * dd(v)[0, 0]

    @BilinearForm
    def axial(u, v, w):
        return dot(grad(u), grad(v))

    kb = bending.assemble(Basis(mesh, ElementLineHermite(), intorder=4)).toarray()
    ka = axial.assemble(Basis(mesh, ElementLineP1(), intorder=2)).toarray()
    kb.setflags(write=False)
    ka.setflags(write=False)
    return kb, ka


def closed_form_bending(l, kappa=1.0):
    """Textbook Euler-Bernoulli stiffness, for tests."""
    return kappa / l ** 3 * np.array([[12, 6 * l, -12, 6 * l],
                                      [6 * l, 4 * l * l, -6 * l, 2 * l * l],
                                      [-12, -6 * l, 12, -6 * l],
                                      [6 * l, 2 * l * l, -6 * l, 4 * l * l]])


def local_stiffness(lengths, kappa, mu):
    """(m, 6, 6) local stiffness, local order ``(u_a, w_a, th_a, u_b, w_b, th_b)``."""
    kb, ka = reference_matrices()
    l = np.asarray(lengths, dtype=float)
    m = len(l)
    S = np.ones((m, 4))
    S[:, 1] = S[:, 3] = l
    k = np.zeros((m, 6, 6))
    bend = (kappa / l ** 3)[:, None, None] * S[:, :, None] * kb[None] * S[:, None, :]
    ib = np.array([1, 2, 4, 5])
    k[:, ib[:, None], ib[None, :]] = bend
    ia = np.array([0, 3])
    k[:, ia[:, None], ia[None, :]] = (mu / l)[:, None, None] * ka[None]
    return k


def local_frames(tangents, normals=None):
    """(m, 3, 3) right-handed orthonormal frames, rows ``(t, e1, e2)``.

    ``tangents`` (m, 3) unit vectors; ``e1`` is ``normals`` (m, 3) made
    perpendicular to ``t`` or, by default, the coordinate axis least aligned
    with ``t`` (``argmin |t_i|``) made perpendicular; ``e2 = t x e1``.
    """
    t = np.asarray(tangents, dtype=float)
    if normals is None:
        normals = np.zeros_like(t)
        normals[np.arange(len(t)), np.argmin(np.abs(t), axis=1)] = 1.0
    e1 = normals - np.einsum("mi,mi->m", normals, t)[:, None] * t
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    return np.stack([t, e1, np.cross(t, e1)], axis=1)


def rotation(tangents, normals=None):
    """Map from global end dofs to local ones, per segment.

    2D: (m, 6, 6) from ``(ux, uy, th)`` pairs to local ``(u, w, th)``.  3D:
    (m, 12, 12), every translation and rotation triple to its components
    along :func:`local_frames` ``(t, e1, e2)``: local ``(u, w1, w2, phi,
    r1, r2)`` per end, the slopes being ``w1' = r2``, ``w2' = -r1``.
    """
    if tangents.shape[1] == 3:
        E = local_frames(tangents, normals)
        T = np.zeros((len(E), 12, 12))
        for o in (0, 3, 6, 9):
            T[:, o:o + 3, o:o + 3] = E
        return T
    c, s = tangents[:, 0], tangents[:, 1]
    m = len(c)
    T = np.zeros((m, 6, 6))
    for o in (0, 3):
        T[:, o, o], T[:, o, o + 1] = c, s
        T[:, o + 1, o], T[:, o + 1, o + 1] = -s, c
        T[:, o + 2, o + 2] = 1.0
    return T


@lru_cache(maxsize=1)
def _reference_factors():
    """Nonzero eigenpairs of the reference matrices embedded in the local 6 dofs.

    Returns ``(lam (3,), phi (3, 6))``: row 0 axial, rows 1-2 bending (before
    the length scaling ``S``).
    """
    kb, ka = reference_matrices()
    wa, va = np.linalg.eigh(ka)
    wb, vb = np.linalg.eigh(kb)
    phi = np.zeros((3, 6))
    phi[0, [0, 3]] = va[:, -1]
    phi[1:, [1, 2, 4, 5]] = vb[:, -2:].T
    lam = np.array([wa[-1], *wb[-2:]])
    assert np.allclose(wa[:-1], 0, atol=1e-10) and np.allclose(wb[:-2], 0, atol=1e-10)
    return lam, phi


@lru_cache(maxsize=1)
def _rotation_basis():
    """(3, 3, 6) ``A, B, C`` with ``F = cos A + sin B + l C`` (see :func:`element_factors`)."""
    _, phi = _reference_factors()
    M = np.zeros((3, 3, 6))
    for o in (0, 3):  # the two end nodes
        M[0, :, o], M[1, :, o] = phi[:, o], -phi[:, o + 1]
        M[0, :, o + 1], M[1, :, o + 1] = phi[:, o + 1], phi[:, o]
        M[2, :, o + 2] = phi[:, o + 2]
    return M


@lru_cache(maxsize=1)
def _basis_3d():
    """(15, 72) ``M`` with ``F = [t, e1, e2, l e1, l e2] M`` for the 3D element.

    Per term r and end, the reference coefficients of :func:`_reference_factors`
    placed on the frame vectors: axial on ``t`` (translation), deflections on
    ``e1``/``e2`` (translation), twist on ``t`` (rotation), slopes of plane 1
    on ``l e2`` and of plane 2 on ``-l e1`` (rotation).
    """
    _, phi = _reference_factors()
    M = np.zeros((5, 3, 6, 2, 6))     # (frame vector, component, term, end, end dof)
    for end in (0, 1):
        u, w, th = phi[:, 3 * end], phi[:, 3 * end + 1], phi[:, 3 * end + 2]
        for c in range(3):
            M[0, c, 0, end, c] = u[0]                      # stretching on t
            M[0, c, 5, end, 3 + c] = u[0]                  # twist on t
            M[1, c, 1:3, end, c] = w[1:]                   # deflection along e1
            M[4, c, 1:3, end, 3 + c] = th[1:]              # its slope: rotation about e2
            M[2, c, 3:5, end, c] = w[1:]                   # deflection along e2
            M[3, c, 3:5, end, 3 + c] = -th[1:]             # its slope: rotation about -e1
    return M.reshape(15, 72)


def _factors_3d(vectors, kappa, mu, kappa_t, normals):
    """The 3D case of :func:`element_factors`."""
    l = np.linalg.norm(vectors, axis=1)
    t = vectors / l[:, None]
    E = local_frames(t, normals)
    basis = np.empty((len(l), 5, 3))
    basis[:, :3] = E
    basis[:, 3:] = l[:, None, None] * E[:, 1:]
    F = (basis.reshape(-1, 15) @ _basis_3d()).reshape(-1, 6, 12)
    lam, _ = _reference_factors()
    kappa_t = torsion_modulus(kappa, kappa_t)
    kb1, kb2 = kappa * lam[1] / l ** 3, kappa * lam[2] / l ** 3
    k = np.column_stack([mu * lam[0] / l, kb1, kb2, kb1, kb2, kappa_t * lam[0] / l])
    return F, k, t, l


def element_factors(vectors, kappa, mu, kappa_t=None, normals=None):
    """Rank-one form of the global element matrices, 2D or 3D by ``vectors``.

    2D (``vectors`` (m, 2)): returns ``(F (m, 3, 6), k (m, 3), t (m, 2),
    lengths (m,))`` with ``K_e = sum_r k_r F_r F_r^T`` in global dof order
    ``(ux, uy, th)_a, (ux, uy, th)_b``; ``r = 0`` is the stretching term,
    ``r = 1, 2`` the bending terms; ``t`` the unit tangents.

    3D (``vectors`` (m, 3)): ``F (m, 6, 12)``, ``k (m, 6)``, ``t (m, 3)``, dof
    order ``(ux, uy, uz, rx, ry, rz)_a, (...)_b``, terms as in :data:`TERMS`;
    ``kappa_t`` the torsion modulus (scalar or (m,); None:
    ``KAPPA_T_RATIO * kappa``), ``normals`` (m, 3) or None the ``e1`` of
    :func:`local_frames` (``K_e`` does not depend on it).
    ``kappa``, ``mu`` scalars or (m,), in force x length^2 and force.
    """
    if vectors.shape[1] == 3:
        return _factors_3d(vectors, kappa, mu, kappa_t, normals)
    l = np.hypot(vectors[:, 0], vectors[:, 1])
    t = vectors / l[:, None]
    lam, _ = _reference_factors()
    # F = cos A + sin B + l C: each end's local (u, w) pair rotated back to
    # (ux, uy), its rotation scaled by l; one (m, 3) x (3, 18) product writes
    # F without (m, 3, 6) temporaries (R = 10 L: 0.11 s against 0.22-0.45 s,
    # bitwise the same result on this machine)
    basis = np.empty((len(l), 3))
    basis[:, :2], basis[:, 2] = t, l
    F = (basis @ _rotation_basis().reshape(3, 18)).reshape(-1, 3, 6)
    k = np.column_stack([mu * lam[0] / l, kappa * lam[1] / l ** 3, kappa * lam[2] / l ** 3])
    return F, k, t, l


def factors_to_blocks(F, k):
    """(m, w, w) blocks ``sum_r k_r F_r F_r^T`` (w = 6 in 2D, 12 in 3D)."""
    return np.einsum("mr,mri,mrj->mij", k, F, F, optimize=True)


def global_stiffness(vectors, kappa, mu, kappa_t=None):
    """(m, w, w) element matrices in global axes, order ``(ux, uy, th)_a, (ux, uy, th)_b``
    (2D, w = 6) or ``(ux, uy, uz, rx, ry, rz)_a, (...)_b`` (3D, w = 12).

    Returns ``(K, T, lengths)``, ``T`` the (m, w, w) rotations to local axes
    (:func:`rotation`).
    """
    F, k, t, lengths = element_factors(vectors, kappa, mu, kappa_t)
    return factors_to_blocks(F, k), rotation(t), lengths


def midpoint_local(d_loc, lengths):
    """Exact midpoint ``(u, w, th)`` from local end values ``d_loc`` (m, 6).

    Cubic Hermite interpolation of ``w`` and linear ``u`` evaluated at ``s = l/2``.
    """
    ua, wa, ta, ub, wb, tb = d_loc.T
    l = lengths
    return np.column_stack([0.5 * (ua + ub),
                            0.5 * (wa + wb) + l * (ta - tb) / 8.0,
                            1.5 * (wb - wa) / l - 0.25 * (ta + tb)])
