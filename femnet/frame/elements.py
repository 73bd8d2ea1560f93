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
"""

from functools import lru_cache

import numpy as np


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


def rotation(tangents):
    """(m, 6, 6) map from global ``(ux, uy, th)`` pairs to local ``(u, w, th)``."""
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


def element_factors(vectors, kappa, mu):
    """Rank-one form of the global element matrices.

    Returns ``(F (m, 3, 6), k (m, 3), t (m, 2), lengths (m,))`` with
    ``K_e = sum_r k_r F_r F_r^T`` in global dof order ``(ux, uy, th)_a, (ux, uy, th)_b``;
    ``r = 0`` is the stretching term, ``r = 1, 2`` the bending terms; ``t`` the
    unit tangents.
    """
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
    """(m, 6, 6) blocks ``sum_r k_r F_r F_r^T``."""
    return np.einsum("mr,mri,mrj->mij", k, F, F, optimize=True)


def global_stiffness(vectors, kappa, mu):
    """(m, 6, 6) element matrices in global axes, order ``(ux, uy, th)_a, (ux, uy, th)_b``.

    Returns ``(K, T, lengths)``, ``T`` the (m, 6, 6) rotations to local axes.
    """
    F, k, t, lengths = element_factors(vectors, kappa, mu)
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
