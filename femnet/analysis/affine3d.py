r"""Affine elastic moduli of 3D fibre networks.

Under an affine strain :math:`\varepsilon` a load-bearing segment of length
``l`` and unit tangent ``t`` stretches by :math:`l\,t\cdot\varepsilon\cdot t`
and does not bend, so the energy per volume is
:math:`\tfrac12\frac{\mu}{V}\sum_s l_s (t_s\cdot\varepsilon\cdot t_s)^2` and

.. math::

    C^{aff}_{ijkl} = \frac{\mu}{V}\sum_s l_s\, t_i t_j t_k t_l
    \;\to\; \rho_b\,\mu\,\langle t_i t_j t_k t_l\rangle ,

``rho_b`` the *load-bearing* length per volume (dangling ends carry no
strain; as in 2D, :mod:`femnet.analysis.affine`).  For directions uniform on
the sphere the fourth moment is isotropic, :math:`\langle t_it_jt_kt_l\rangle
= c(\delta_{ij}\delta_{kl} + \delta_{ik}\delta_{jl} + \delta_{il}\delta_{jk})`,
and the full contraction (``1 = 3 c (3 + 3 + 3) / 3 = 15 c``) gives
``c = 1/15`` (so :math:`\langle t_x^4\rangle = 1/5`,
:math:`\langle t_x^2t_y^2\rangle = 1/15`).  Comparing with the isotropic
:math:`C_{ijkl} = \lambda\delta_{ij}\delta_{kl} + G(\delta_{ik}\delta_{jl}+\delta_{il}\delta_{jk})`:

.. math::

    \lambda = G = \frac{\rho_b\mu}{15},\quad K = \lambda + \tfrac23 G = \frac{\rho_b\mu}{9},\quad
    E = \frac{G(3\lambda+2G)}{\lambda+G} = \frac{\rho_b\mu}{6},\quad
    \nu = \frac{\lambda}{2(\lambda+G)} = \frac14 ,

``C11 = rho_b mu/5``, ``C12 = C44 = rho_b mu/15`` (the Cauchy relation
``C12 = C44`` of central forces; 2D: ``G = rho_b mu/8``, ``nu = 1/3``).

Backbone density of random rods (:mod:`femnet.network.rods3d`): a rod with a
Poisson number (mean :math:`\nu`) of crosslinks placed uniformly spans
:math:`L[1 + e^{-\nu} - 2(1-e^{-\nu})/\nu]` between its outer crosslinks (the
2D result, which depends on :math:`\nu` only), and the rod number density is
:math:`n = \nu/\bar V_{ex}(L, D)`, so

.. math::

    \rho_b = \frac{\nu L}{\bar V_{ex}}\Big[1 + e^{-\nu} - \frac{2(1-e^{-\nu})}{\nu}\Big],
    \qquad G_{aff} = \frac{\mu\rho_b}{15},

with :math:`\nu(L/l_c)` the generator's
(:func:`~femnet.network.rods3d.nu_from_L_over_lc_capture`, end contacts
counted; the span factor is that of uniform positions, good to ``O(D/L)``;
before pruning, like the 2D closed form).  Unlike 2D it depends on the
capture distance ``D``: at fixed ``l_c`` the rod density scales like ``1/D``.

Voigt order everywhere: ``(xx, yy, zz, yz, xz, xy)`` with engineering shears
``gamma_yz = 2 eps_yz``; energy per volume ``1/2 e^T C e``.
"""

import numpy as np

from femnet.errors import FemnetError

#: Voigt pairs (i, j) of the six components
VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))


def strain_projection(t):
    """(m, 6) row ``p`` with ``t . eps . t = p . e`` for Voigt strains ``e``; ``t`` (m, 3) unit."""
    t = np.asarray(t, dtype=float)
    return np.column_stack([t[:, 0] ** 2, t[:, 1] ** 2, t[:, 2] ** 2,
                            t[:, 1] * t[:, 2], t[:, 0] * t[:, 2], t[:, 0] * t[:, 1]])


def affine_tensor3d(net, volume=None):
    """Exact affine stretching tensor (6, 6) of one 3D network (segments between crosslinks).

    ``volume`` defaults to ``prod(net.box)``.  Uses ``net.segment_vectors()``
    (m, 3) and ``net.mu``.
    """
    v = np.asarray(net.segment_vectors(), dtype=float)
    if v.ndim != 2 or v.shape[1] != 3:
        raise FemnetError(f"affine_tensor3d needs (m, 3) segment vectors (got {v.shape})")
    if volume is None:
        if net.box is None:
            raise FemnetError("affine_tensor3d needs a volume or a periodic box")
        volume = float(np.prod(net.box))
    if not volume > 0:
        raise FemnetError(f"volume must be positive (got {volume})")
    l = np.linalg.norm(v, axis=1)
    p = strain_projection(v / l[:, None])
    return net.mu / volume * np.einsum("s,si,sj->ij", l, p, p)


def isotropic_fourth_moment():
    r""":math:`\langle t_it_jt_kt_l\rangle` (3, 3, 3, 3) of directions uniform on the sphere."""
    d = np.eye(3)
    return (np.einsum("ij,kl->ijkl", d, d) + np.einsum("ik,jl->ijkl", d, d)
            + np.einsum("il,jk->ijkl", d, d)) / 15.0


def to_voigt(C4):
    """(..., 3, 3, 3, 3) elastic tensor -> (..., 6, 6) Voigt (engineering shears)."""
    C4 = np.asarray(C4)
    out = np.empty(C4.shape[:-4] + (6, 6))
    for a, (i, j) in enumerate(VOIGT):
        for b, (k, l) in enumerate(VOIGT):
            out[..., a, b] = C4[..., i, j, k, l]
    return out


def isotropic_affine(rho_b, mu=1.0):
    """Affine moduli of isotropic straight rods of backbone length density ``rho_b``.

    Returns dict ``G``, ``K``, ``E``, ``nu``, ``lam`` and the Voigt tensor
    ``C`` (6, 6) (module docstring: ``G = lam = rho_b mu/15``, ``K = rho_b mu/9``,
    ``E = rho_b mu/6``, ``nu = 1/4``).
    """
    if not np.isfinite(rho_b) or rho_b < 0:
        raise FemnetError(f"length density must be >= 0 (got {rho_b})")
    G = rho_b * mu / 15.0
    return dict(G=G, lam=G, K=rho_b * mu / 9.0, E=rho_b * mu / 6.0, nu=0.25,
                C=rho_b * mu * to_voigt(isotropic_fourth_moment()))


def backbone_density3d(L, l_c, capture=None):
    """Load-bearing length per volume of random rods (module docstring), before pruning.

    ``capture`` defaults to ``0.05 l_c`` (:data:`femnet.network.rods3d.CAPTURE`).
    """
    from femnet.network.rods3d import CAPTURE, excluded_volume, nu_from_L_over_lc_capture

    D = CAPTURE * l_c if capture is None else float(capture)
    if not 0 < D < L:
        raise FemnetError(f"capture distance must lie in (0, L) (got {D})")
    nu = nu_from_L_over_lc_capture(L / l_c, D / L)      # the generator's rod number (end contacts counted)
    span = 1.0 + np.exp(-nu) - 2.0 * (-np.expm1(-nu)) / nu
    return nu * L / excluded_volume(L, D) * span


def G_aff3d(L, l_c, capture=None, mu=1.0):
    """Affine shear modulus ``mu rho_b / 15`` of random rods (closed form)."""
    return mu * backbone_density3d(L, l_c, capture) / 15.0


def isotropic_moduli3d(C):
    """``(G, K, E, nu)`` of the isotropic projection of a (..., 6, 6) Voigt tensor.

    From the two invariants ``C_iijj = 9 lam + 6 G`` (sum of the normal block)
    and ``C_ijij = 3 lam + 12 G`` (``C11 + C22 + C33 + 2 (C44 + C55 + C66)``):
    ``G = (3 C_ijij - C_iijj)/30``, ``lam = (2 C_iijj - C_ijij)/15``.
    """
    C = np.asarray(C, dtype=float)
    iijj = C[..., :3, :3].sum(axis=(-1, -2))
    d = np.diagonal(C, axis1=-2, axis2=-1)
    ijij = d[..., :3].sum(-1) + 2 * d[..., 3:].sum(-1)
    G = (3 * ijij - iijj) / 30.0
    lam = (2 * iijj - ijij) / 15.0
    K = lam + 2 * G / 3
    E = 9 * K * G / (3 * K + G)
    nu = (3 * K - 2 * G) / (2 * (3 * K + G))
    return G, K, E, nu
