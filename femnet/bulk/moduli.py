r"""Moduli from a 2D Voigt tensor ``C`` (order xx, yy, xy; engineering shear).

Per network (no isotropic averaging):

* ``G = C_66``: shear modulus for (simple or pure) shear in the box axes;
* uniaxial stress along x with the lateral *and* shear stress relaxed to
  zero: with the compliance ``S = C^{-1}``, ``Y = 1/S_11`` and
  ``nu = -S_12/S_11``; ``Y_y, nu_y`` the same along y;
* ``B = (C_11 + C_22 + 2 C_12)/4``: 2D bulk modulus under an imposed
  isotropic dilation ``eps = delta I`` (energy per area ``2 B delta^2``;
  for an isotropic tensor it equals ``1/(S_11 + S_22 + 2 S_12)``).

For an isotropic tensor (``C_11 = C_22 = B + G``, ``C_12 = B - G``,
``C_66 = G``): ``Y = 4 B G/(B + G)`` and ``nu = (B - G)/(B + G)``.
"""

import numpy as np

FIELDS = ("G", "Y", "nu", "B", "Y_y", "nu_y")


def moduli(C):
    """dict of ``G, Y, nu, B, Y_y, nu_y`` (arrays if ``C`` is (..., 3, 3)); nan if singular."""
    C = np.asarray(C, dtype=float)
    out = {"G": C[..., 2, 2], "B": 0.25 * (C[..., 0, 0] + C[..., 1, 1] + 2 * C[..., 0, 1])}
    det = np.linalg.det(C)
    scale = np.max(np.abs(C), axis=(-2, -1)) ** 3
    good = np.abs(det) > 1e-12 * np.maximum(scale, 1e-300)
    S = np.linalg.inv(np.where(good[..., None, None], C, np.eye(3)))
    nan = np.where(good, 1.0, np.nan)
    out["Y"] = nan / S[..., 0, 0]
    out["nu"] = -nan * S[..., 0, 1] / S[..., 0, 0]
    out["Y_y"] = nan / S[..., 1, 1]
    out["nu_y"] = -nan * S[..., 0, 1] / S[..., 1, 1]
    return {k: (float(v) if np.ndim(v) == 0 else v) for k, v in out.items()}


def isotropic_C(G, B):
    """Voigt tensor of an isotropic 2D solid."""
    return np.array([[B + G, B - G, 0.0], [B - G, B + G, 0.0], [0.0, 0.0, G]])
