r"""Density and stiffness parameters of Mikado networks.

Notation (paper, section II): ``L`` filament length, ``l_c`` mean distance
between consecutive crosslinks along a filament (dangling ends excluded),
``l_b = sqrt(kappa/mu)`` bending length, ``lam`` the nonaffinity length
:math:`\lambda = l_c (l_c/l_b)^{1/3}`.

Stick density :math:`q = N L^2 / A`.  Two sticks of length ``L`` placed
uniformly in an area ``A`` cross with probability :math:`2L^2/(\pi A)`, so a
filament carries a Poisson number of crossings with mean
:math:`\nu = 2q/\pi`, placed uniformly along it.  With ``k`` crossings a
filament has ``k-1`` load-bearing segments spanning, on average,
``L (k-1)/(k+1)``.  ``l_c`` is total load-bearing length over number of
load-bearing segments (a ratio of ensemble sums), which gives

.. math::

    \frac{l_c}{L} = \frac{1 + e^{-\nu} - 2(1-e^{-\nu})/\nu}{\nu - 1 + e^{-\nu}}
    \;\xrightarrow{\nu\to\infty}\; \frac{1}{\nu}\Big(1 - \frac{1}{\nu}\Big).
"""

import numpy as np
from scipy.optimize import brentq

from femnet.errors import FemnetError


def lc_over_L(nu):
    """Mean segment length ``l_c/L`` for ``nu`` Poisson crossings per filament."""
    nu = np.asarray(nu, dtype=float)
    e = np.exp(-nu)
    span = 1.0 + e - 2.0 * (-np.expm1(-nu)) / nu
    return span / (nu - 1.0 + e)


def nu_from_L_over_lc(L_over_lc):
    """Invert :func:`lc_over_L`: crossings per filament for a given ``L/l_c``."""
    target = float(L_over_lc)
    if not np.isfinite(target) or target <= 3.0:
        # l_c/L -> 1/3 as nu -> 0 (two crossings placed uniformly): L/l_c > 3 always
        raise FemnetError(f"L/l_c must be a number > 3 (got {L_over_lc!r})")
    return brentq(lambda nu: 1.0 / lc_over_L(nu) - target, 1e-6, 10.0 * target + 10.0,
                  xtol=1e-13, rtol=1e-13)


def q_to_nu(q):
    """Mean crossings per filament, ``nu = 2 q / pi``."""
    return 2.0 * q / np.pi


def q_from_L_over_lc(L_over_lc):
    """Stick density ``q = N L^2/A`` giving mean crosslink spacing ``l_c``."""
    return 0.5 * np.pi * nu_from_L_over_lc(L_over_lc)


def stiffness(l_c, L=1.0, mu=1.0, l_b=None, lam=None):
    """Resolve the bending stiffness from ``l_b`` or ``lam``.

    Returns ``(l_b, kappa, lam)`` with ``kappa = mu l_b^2`` and
    ``lam = l_c (l_c/l_b)^{1/3}``.  Exactly one of ``l_b`` and ``lam`` must be
    given, in the same length unit as ``L``.
    """
    if (l_b is None) == (lam is None):
        raise FemnetError("give exactly one of l_b and lambda")
    if lam is not None:
        lam = float(lam)
        if not lam > 0 or not np.isfinite(lam):
            raise FemnetError(f"lambda must be positive (got {lam})")
        l_b = l_c * (l_c / lam) ** 3
    l_b = float(l_b)
    if not l_b > 0 or not np.isfinite(l_b):
        raise FemnetError(f"l_b must be positive (got {l_b})")
    if not mu > 0:
        raise FemnetError(f"mu must be positive (got {mu})")
    return l_b, mu * l_b ** 2, l_c * (l_c / l_b) ** (1.0 / 3.0)
