r"""Moduli from a Voigt tensor ``C``: 2D (3 x 3, order xx, yy, xy) or 3D (6 x 6,
order xx, yy, zz, yz, xz, xy); engineering shears in both.

2D, per network (no isotropic averaging), :func:`moduli` of a (3, 3) tensor:

* ``G = C_66``: shear modulus for (simple or pure) shear in the box axes;
* uniaxial stress along x with the lateral *and* shear stress relaxed to
  zero: with the compliance ``S = C^{-1}``, ``Y = 1/S_11`` and
  ``nu = -S_12/S_11``; ``Y_y, nu_y`` the same along y;
* ``B = (C_11 + C_22 + 2 C_12)/4``: 2D bulk modulus under an imposed
  isotropic dilation ``eps = delta I`` (energy per area ``2 B delta^2``;
  for an isotropic tensor it equals ``1/(S_11 + S_22 + 2 S_12)``).

For an isotropic tensor (``C_11 = C_22 = B + G``, ``C_12 = B - G``,
``C_66 = G``): ``Y = 4 B G/(B + G)`` and ``nu = (B - G)/(B + G)``.

3D, :func:`moduli` of a (6, 6) tensor: the best isotropic fit.  The
isotropic tensors ``C_ijkl = lam d_ij d_kl + G (d_ik d_jl + d_il d_jk)`` form
a two-dimensional subspace; the orthogonal projection of ``C`` on it (in the
Frobenius norm of the fourth-order tensor) keeps the two invariants

.. math::

    C_{iijj} = d^2\lambda + 2 d G, \qquad C_{ijij} = d\lambda + d(d + 1) G

(``d`` the dimension), hence :func:`isotropic_projection`

.. math::

    G = \frac{C_{ijij} - C_{iijj}/d}{(d + 2)(d - 1)}, \qquad
    K = \lambda + \frac{2G}{d} = \frac{C_{iijj}}{d^2},

in 3D ``K = C_iijj/9``, ``G = (C_ijij - C_iijj/3)/10``; in Voigt form
``C_iijj = sum C[:d, :d]`` and ``C_ijij = sum_{I<d} C_II + 2 sum_{I>=d} C_II``.
Then ``E = 9 K G/(3 K + G)``, ``nu = (3 K - 2 G)/(2 (3 K + G))``.  The same
projection in 2D gives ``G = (C_11 + C_22)/8 - C_12/4 + C_66/2`` and ``B``
above (:func:`femnet.analysis.affine.isotropic_moduli`).  :func:`anisotropy`
is the relative distance ``|C - C_iso| / |C|`` in the same norm (0 for an
isotropic tensor; ``sqrt(2/5) = 0.632`` for the stretching tensor of the
simple-cubic lattice, ``diag(1, 1, 1, 0, 0, 0)``).
The affine tensor of straight segments has the exact projection
``G = rho mu/15``, ``K = rho mu/9`` (``nu = 1/4``) in 3D for *any*
orientations (one segment: ``C_iijj = C_ijij = mu l/V``).

Also in 3D: ``Y_x = 1/S_11`` and ``nu_xy = -S_12/S_11`` (uniaxial stress
along x, every other stress relaxed) and ``G_xy = C_66``, per network.
"""

import numpy as np

from femnet.bulk.strain import VOIGT_PAIRS, voigt_dim

FIELDS = ("G", "Y", "nu", "B", "Y_y", "nu_y")
FIELDS3 = ("G", "K", "E", "nu", "aniso", "Y_x", "nu_xy", "G_xy")


def _compliance(C):
    """``(S, good)``: inverse of ``C`` where it is not singular (``good``), identity elsewhere."""
    n = C.shape[-1]
    det = np.linalg.det(C)
    scale = np.max(np.abs(C), axis=(-2, -1)) ** n
    good = np.abs(det) > 1e-12 * np.maximum(scale, 1e-300)
    return np.linalg.inv(np.where(good[..., None, None], C, np.eye(n))), good


def _scalar(out):
    return {k: (float(v) if np.ndim(v) == 0 else v) for k, v in out.items()}


def moduli(C):
    """dict of moduli of a (..., 3, 3) (2D: ``G, Y, nu, B, Y_y, nu_y``) or
    (..., 6, 6) (3D: :data:`FIELDS3`) Voigt tensor; nan where singular (the
    compliance-based ones)."""
    C = np.asarray(C, dtype=float)
    if C.shape[-1] == 6:
        return _moduli3(C)
    out = {"G": C[..., 2, 2], "B": 0.25 * (C[..., 0, 0] + C[..., 1, 1] + 2 * C[..., 0, 1])}
    S, good = _compliance(C)
    nan = np.where(good, 1.0, np.nan)
    out["Y"] = nan / S[..., 0, 0]
    out["nu"] = -nan * S[..., 0, 1] / S[..., 0, 0]
    out["Y_y"] = nan / S[..., 1, 1]
    out["nu_y"] = -nan * S[..., 0, 1] / S[..., 1, 1]
    return _scalar(out)


def _moduli3(C):
    G, K = isotropic_projection(C)
    out = dict(G=G, K=K, E=9 * K * G / (3 * K + G), nu=(3 * K - 2 * G) / (2 * (3 * K + G)),
               aniso=anisotropy(C), G_xy=C[..., 5, 5])
    S, good = _compliance(C)
    nan = np.where(good, 1.0, np.nan)
    out["Y_x"] = nan / S[..., 0, 0]
    out["nu_xy"] = -nan * S[..., 0, 1] / S[..., 0, 0]
    return _scalar(out)


def isotropic_projection(C):
    """``(G, K)`` of the isotropic projection of a (..., n, n) Voigt tensor
    (module docstring; ``K`` is the 2D bulk modulus ``B`` for n = 3)."""
    C = np.asarray(C, dtype=float)
    d = voigt_dim(C.shape[-1])
    diag = np.diagonal(C, axis1=-2, axis2=-1)
    iijj = C[..., :d, :d].sum(axis=(-1, -2))
    ijij = diag[..., :d].sum(-1) + 2 * diag[..., d:].sum(-1)
    return (ijij - iijj / d) / ((d + 2) * (d - 1)), iijj / d ** 2


def _isotropic_basis(n):
    """``(Lam, Gm)`` (n, n): the Voigt forms of ``d_ij d_kl`` and ``d_ik d_jl + d_il d_jk``."""
    d = voigt_dim(n)
    lam = np.zeros((n, n))
    lam[:d, :d] = 1.0
    return lam, np.diag(np.where(np.arange(n) < d, 2.0, 1.0))


def isotropic_tensor(G, K, dim):
    """Voigt tensor (3, 3) or (6, 6) of an isotropic solid of shear modulus ``G``
    and bulk modulus ``K`` (2D: the area bulk modulus ``B``)."""
    Lam, Gm = _isotropic_basis(len(VOIGT_PAIRS[dim]))
    return (K - 2.0 * G / dim) * Lam + G * Gm


def isotropic_C(G, B):
    """Voigt tensor of an isotropic 2D solid."""
    return np.array([[B + G, B - G, 0.0], [B - G, B + G, 0.0], [0.0, 0.0, G]])


def _weights(n):
    """(n,) multiplicity of each Voigt component among the tensor's index pairs (1 or 2)."""
    d = voigt_dim(n)
    return np.where(np.arange(n) < d, 1.0, 2.0)


def tensor_norm(C):
    """Frobenius norm of the fourth-order tensor of a (..., n, n) Voigt tensor."""
    C = np.asarray(C, dtype=float)
    w = _weights(C.shape[-1])
    return np.sqrt(np.einsum("i,j,...ij->...", w, w, C ** 2))


def anisotropy(C):
    """``|C - C_iso| / |C|`` (:func:`tensor_norm`), ``C_iso`` the isotropic projection."""
    C = np.asarray(C, dtype=float)
    n = C.shape[-1]
    d = voigt_dim(n)
    G, K = isotropic_projection(C)
    Lam, Gm = _isotropic_basis(n)
    iso = np.asarray(K - 2 * G / d)[..., None, None] * Lam + np.asarray(G)[..., None, None] * Gm
    return tensor_norm(C - iso) / np.maximum(tensor_norm(C), 1e-300)
