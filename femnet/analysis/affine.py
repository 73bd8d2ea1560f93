r"""Affine elastic moduli of Mikado networks.

Under an affine strain :math:`\varepsilon` every load-bearing segment of length
``l`` and tangent ``t`` stretches by :math:`l\, t\cdot\varepsilon\cdot t` and does
not bend, so the energy per area is
:math:`\tfrac12 \frac{\mu}{A}\sum_s l_s (t_s\cdot\varepsilon\cdot t_s)^2` and

.. math::

    C^{aff}_{ijkl} = \frac{\mu}{A} \sum_s l_s\, t_i t_j t_k t_l .

For isotropic orientations :math:`\langle t_x^4\rangle = 3/8`,
:math:`\langle t_x^2 t_y^2\rangle = 1/8`, hence :math:`C_{1111} = 3\mu\rho_b/8`,
:math:`C_{1122} = C_{1212} = \mu\rho_b/8`: shear modulus
:math:`\mu_{aff} = \mu\rho_b/8`, 2D bulk modulus ``mu rho_b / 4``, Young's
modulus ``Y_aff = 4 B G/(B + G) = mu rho_b / 3`` and Poisson ratio
``(B - G)/(B + G) = 1/3`` (the Cauchy relation ``lambda = G`` of central forces;
*not* the 1/2 the paper quotes for the affine limit).  Here
:math:`\rho_b` is the *load-bearing* line density (dangling ends carry no
strain).  For Poisson crossings (:mod:`femnet.network.density`) a filament of
length ``L`` spans on average :math:`L[1 + e^{-\nu} - 2(1 - e^{-\nu})/\nu]`
between its outer crosslinks, and the stick line density is
:math:`q/L = \pi\nu/(2L)`, so

.. math::

    \mu_{aff}(L, l_c) = \frac{\pi \mu \nu}{16 L}
        \Big[1 + e^{-\nu} - \frac{2(1 - e^{-\nu})}{\nu}\Big]
    \;\xrightarrow{\nu\to\infty}\; \frac{\pi\mu}{16\, l_c}\Big(1 - \frac{1}{\nu} + \dots\Big),

with :math:`\nu(L/l_c)` from :func:`~femnet.network.density.nu_from_L_over_lc`.
It depends on ``L`` and ``l_c`` only, not on the bending stiffness.
"""

import numpy as np

from femnet.network.density import nu_from_L_over_lc


def backbone_density(L, l_c):
    """Load-bearing line density ``rho_b`` (length per area) for Poisson crossings."""
    nu = nu_from_L_over_lc(L / l_c)
    span = 1.0 + np.exp(-nu) - 2.0 * (-np.expm1(-nu)) / nu
    return 0.5 * np.pi * nu / L * span


def mu_aff(L, l_c, mu=1.0):
    """Affine shear modulus ``mu rho_b / 8`` (closed form, see module docstring)."""
    return mu * backbone_density(L, l_c) / 8.0


def affine_tensor(net, area):
    """Exact affine stiffness of one network in Voigt form (3, 3).

    Order ``(xx, yy, xy)`` with engineering shear ``gamma = 2 eps_xy``, so that
    the energy per area is ``1/2 e^T C e`` with ``e = (eps_xx, eps_yy, gamma)``.
    """
    v = net.segment_vectors()
    l = np.hypot(*v.T)
    t = v / l[:, None]
    # strain projection t.eps.t = e . (tx^2, ty^2, tx ty)
    p = np.column_stack([t[:, 0] ** 2, t[:, 1] ** 2, t[:, 0] * t[:, 1]])
    return net.mu / area * np.einsum("s,si,sj->ij", l, p, p)


def isotropic_moduli(C):
    """``(G, B, Y, nu)`` of a (3, 3) Voigt tensor, isotropically averaged.

    ``G`` shear, ``B`` 2D bulk, ``Y`` Young's and ``nu`` Poisson ratio under
    uniaxial stress, from the isotropic projection of ``C``
    (``C11 = (C_xx + C_yy)/2``, ``C12``, ``C66`` averaged in the standard way).
    """
    C = np.asarray(C)
    c11 = 0.5 * (C[..., 0, 0] + C[..., 1, 1])
    c12 = C[..., 0, 1]
    c66 = C[..., 2, 2]
    # isotropic part: mu from the two shear measures, lambda from the rest
    G = (c11 - c12 + 2 * c66) / 4.0
    lam = (c11 + 3 * c12 - 2 * c66) / 4.0
    B = lam + G
    Y = 4 * B * G / (B + G)
    nu = (B - G) / (B + G)
    return G, B, Y, nu
