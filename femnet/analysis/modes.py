r"""Angular mode decomposition of mean displacement fields.

This is the single mode-fitting implementation shared by the network and the
continuum analysis (Head, Levine & MacKintosh 2005, section "Decomposition of
mean displacement field"), so that network and continuum curves are directly
comparable.

Conventions
-----------
Everything is expressed in the frame of the filament axis
:math:`\hat n = (1, 0)`.  :math:`\theta` is the polar angle of the position
:math:`\mathbf r` measured from :math:`\hat n`, and
:math:`\hat r = (\cos\theta, \sin\theta)`.

Monopole (point force) ansatz, paper eq. ``defn_g`` with :math:`f/\mu_{aff}`
factored out:

.. math::

    G_{ij}(r, \theta) = g^{(r)} \hat r_i \hat r_j + g^{(n)} \hat n_i \hat n_j
                        + g^{(f)} \delta_{ij},

where ``G[..., i, j]`` is displacement component *i* for a unit force along
axis *j* (``j = 0``: force parallel to :math:`\hat n`, ``j = 1``: force
perpendicular, rotated by +90 degrees).

Dipole ansatz (paper eq. ``h_modes``; the paper's Appendix calls
:math:`h^{(n)}` :math:`h^{(f)}` because there :math:`\hat f = \hat n`):

.. math::

    u_i = h^{(r)} \hat r_i (\hat r\cdot\hat n) + h^{(n)} \hat n_i .

Every scalar :math:`g^{(\cdot)}, h^{(\cdot)}` is expanded as

.. math::

    g(\theta) = g_0 + 2 \sum_{m > 0,\ m\ \mathrm{even}} g_m \cos(m\theta),

so the weight of mode *m* in the design matrix is :math:`w_0 = 1`,
:math:`w_{m>0} = 2`.

Fits are weighted least squares over the angular samples, vectorised over any
leading batch axes (for instance radial bins).  They are solved through a
batched SVD of the :math:`\sqrt{w}`-scaled design matrix (never the normal
equations), and bins whose design is rank deficient (too few non-empty
samples) return NaN coefficients instead of garbage.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "MONOPOLE_FIELDS", "DIPOLE_FIELDS", "ModeFit", "monopole_basis",
    "dipole_basis", "fit_monopole", "fit_dipole", "fit_general",
    "fit_amplitude",
]

MONOPOLE_FIELDS = ("g_r", "g_n", "g_f")
DIPOLE_FIELDS = ("h_r", "h_n")

#: relative singular-value threshold below which a bin counts as rank deficient
_RCOND = 1e-10


@dataclass
class ModeFit:
    """Result of a mode fit.

    Attributes
    ----------
    ms : tuple of int
        The even angular orders fitted, e.g. ``(0, 2, 4)``.
    coeffs : dict of str -> ndarray
        Field name (``"g_r"``, ...) -> coefficients of shape
        ``batch + (len(ms),)``; ``coeffs[name][..., k]`` is the mode
        ``ms[k]`` in the convention :math:`g = g_0 + 2\\sum g_m \\cos m\\theta`.
        NaN where the bin had too few samples.
    residual : ndarray
        Shape ``batch``: :math:`\\|d - B a\\|_w / \\|d\\|_w`, the weighted
        2-norm over samples and components of the part of the data the
        ansatz cannot represent (antisymmetric part of a tensor, odd-m and
        sine terms, modes beyond ``ms``).  NaN for rank-deficient bins,
        0 for bins whose data are identically zero.
    """

    ms: tuple
    coeffs: dict = field(default_factory=dict)
    residual: np.ndarray = None

    def column(self, field_name, m):
        """Coefficients of one field and one order.

        Parameters
        ----------
        field_name : str
            One of :data:`MONOPOLE_FIELDS` or :data:`DIPOLE_FIELDS`.
        m : int
            Angular order, must be in :attr:`ms`.

        Returns
        -------
        ndarray
            Shape ``batch``.
        """
        if m not in self.ms:
            raise KeyError(f"order m={m} was not fitted (ms={self.ms})")
        return self.coeffs[field_name][..., self.ms.index(m)]


def rotation(phi):
    """The 2x2 matrix of a rotation by ``phi`` (radians, counter-clockwise);
    ``rotation(-angle(n))`` takes lab-frame vectors into the n-frame."""
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s], [s, c]])


def _mode_weights(theta, ms):
    """``w_m cos(m theta)`` with w_0 = 1, w_m = 2: shape theta.shape + (len(ms),)."""
    ms = np.asarray(ms, dtype=float)
    w = np.where(ms == 0, 1.0, 2.0)
    return w * np.cos(np.asarray(theta, dtype=float)[..., None] * ms)


def monopole_basis(theta, ms=(0, 2, 4)):
    r"""Design matrix of the monopole ansatz.

    Parameters
    ----------
    theta : array_like
        Polar angles from :math:`\hat n`, any shape.
    ms : sequence of int
        Even orders.

    Returns
    -------
    ndarray
        Shape ``theta.shape + (4, 3*len(ms))``.  Row index runs over the
        flattened tensor ``(G00, G01, G10, G11)``, column index over
        ``[g_r_m..., g_n_m..., g_f_m...]``:

        .. math::

            G_{ij} = \sum_m w_m\cos(m\theta)\,[g^{(r)}_m \hat r_i\hat r_j
                     + g^{(n)}_m \hat n_i\hat n_j + g^{(f)}_m\delta_{ij}].
    """
    theta = np.asarray(theta, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    one, zero = np.ones_like(theta), np.zeros_like(theta)
    rr = np.stack([c * c, c * s, c * s, s * s], axis=-1)      # r_i r_j
    nn = np.stack([one, zero, zero, zero], axis=-1)           # n_i n_j
    dd = np.stack([one, zero, zero, one], axis=-1)            # delta_ij
    cm = _mode_weights(theta, ms)                             # (..., M)
    blocks = [t[..., :, None] * cm[..., None, :] for t in (rr, nn, dd)]
    return np.concatenate(blocks, axis=-1)


def dipole_basis(theta, ms=(0, 2, 4)):
    r"""Design matrix of the dipole ansatz.

    Parameters
    ----------
    theta : array_like
        Polar angles from :math:`\hat n`, any shape.
    ms : sequence of int
        Even orders.

    Returns
    -------
    ndarray
        Shape ``theta.shape + (2, 2*len(ms))``: rows ``(u_x, u_y)`` in the
        n-frame, columns ``[h_r_m..., h_n_m...]`` for
        :math:`u_i = h^{(r)}\hat r_i\cos\theta + h^{(n)}\hat n_i`.
    """
    theta = np.asarray(theta, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    rn = np.stack([c * c, s * c], axis=-1)                    # r_i (r.n)
    n = np.stack([np.ones_like(theta), np.zeros_like(theta)], axis=-1)
    cm = _mode_weights(theta, ms)
    return np.concatenate([t[..., :, None] * cm[..., None, :] for t in (rn, n)],
                          axis=-1)


def _weighted_lstsq(design, data, weights):
    """Batched weighted least squares through an SVD.

    Parameters
    ----------
    design : ndarray, shape (..., k, c, p)
    data : ndarray, shape (..., k, c) or (..., k, c, q)
    weights : ndarray, shape (..., k)

    Returns
    -------
    coef : ndarray, shape (..., p) or (..., p, q); NaN for rank-deficient bins
    resid : ndarray, shape (...) or (..., q) is not used; residual norm ratio
        over samples and components (and all q columns together).
    """
    vec = data.ndim == design.ndim - 1
    if vec:
        data = data[..., None]
    sw = np.sqrt(np.clip(np.nan_to_num(weights), 0.0, None))
    batch = np.broadcast_shapes(design.shape[:-3], data.shape[:-3], sw.shape[:-1])
    k, c, p = design.shape[-3:]
    q = data.shape[-1]
    A = np.broadcast_to(design * sw[..., :, None, None], batch + (k, c, p))
    y = np.broadcast_to(np.nan_to_num(data) * sw[..., :, None, None],
                        batch + (k, c, q))
    A = A.reshape(batch + (k * c, p))
    y = y.reshape(batch + (k * c, q))
    U, S, Vt = np.linalg.svd(A, full_matrices=False)
    smax = S[..., :1]
    ok = (S.shape[-1] == p) & np.all(S > _RCOND * np.maximum(smax, 1e-300), axis=-1)
    ok &= smax[..., 0] > 0
    Sinv = np.where(S > 0, 1.0 / np.where(S > 0, S, 1.0), 0.0)
    coef = np.einsum("...ji,...j,...kj,...kq->...iq", Vt, Sinv, U, y)
    fit = np.einsum("...kp,...pq->...kq", A, coef)
    rn = np.sqrt(np.sum((y - fit) ** 2, axis=(-2, -1)))
    dn = np.sqrt(np.sum(y ** 2, axis=(-2, -1)))
    resid = np.where(dn > 0, rn / np.where(dn > 0, dn, 1.0), 0.0)
    coef = np.where(ok[..., None, None], coef, np.nan)
    resid = np.where(ok, resid, np.nan)
    if vec:
        coef = coef[..., 0]
    return coef, resid


def _default_weights(theta, weights):
    theta = np.asarray(theta, dtype=float)
    if weights is None:
        return np.ones_like(theta)
    return np.asarray(weights, dtype=float)


def fit_monopole(theta, G, weights=None, ms=(0, 2, 4)):
    r"""Fit the monopole modes :math:`g^{(r)}_m, g^{(n)}_m, g^{(f)}_m`.

    Minimises :math:`\sum_k w_k \sum_{ij} (G_{ij,k} - G^{\rm ansatz}_{ij}(\theta_k))^2`.

    Parameters
    ----------
    theta : array_like, shape (..., k)
        Sample angles from :math:`\hat n`.
    G : array_like, shape (..., k, 2, 2)
        ``G[..., k, i, j]``: displacement component *i* at sample *k* for a
        unit force along axis *j*, in the n-frame, with :math:`f/\mu_{aff}`
        divided out.
    weights : array_like, shape (..., k), optional
        Non-negative sample weights (e.g. counts per angular cell; zero marks
        an empty cell).  Default: all ones.
    ms : sequence of int
        Even orders to fit.

    Returns
    -------
    ModeFit
        Coefficients for :data:`MONOPOLE_FIELDS`.
    """
    ms = tuple(int(m) for m in ms)
    theta = np.asarray(theta, dtype=float)
    G = np.asarray(G, dtype=float)
    d = G.reshape(G.shape[:-2] + (4,))
    coef, resid = _weighted_lstsq(monopole_basis(theta, ms), d,
                                  _default_weights(theta, weights))
    M = len(ms)
    coeffs = {name: coef[..., i * M:(i + 1) * M] for i, name in enumerate(MONOPOLE_FIELDS)}
    return ModeFit(ms=ms, coeffs=coeffs, residual=resid)


def fit_dipole(theta, u, weights=None, ms=(0, 2, 4)):
    r"""Fit the dipole modes :math:`h^{(r)}_m, h^{(n)}_m`.

    Parameters
    ----------
    theta : array_like, shape (..., k)
        Sample angles from :math:`\hat n`.
    u : array_like, shape (..., k, 2)
        Displacements in the n-frame.
    weights : array_like, shape (..., k), optional
        Non-negative sample weights; zero marks an empty cell.
    ms : sequence of int
        Even orders to fit.

    Returns
    -------
    ModeFit
        Coefficients for :data:`DIPOLE_FIELDS` (``h_n`` is the Appendix's
        :math:`h^{(f)}`).
    """
    ms = tuple(int(m) for m in ms)
    theta = np.asarray(theta, dtype=float)
    coef, resid = _weighted_lstsq(dipole_basis(theta, ms), np.asarray(u, dtype=float),
                                  _default_weights(theta, weights))
    M = len(ms)
    coeffs = {name: coef[..., i * M:(i + 1) * M] for i, name in enumerate(DIPOLE_FIELDS)}
    return ModeFit(ms=ms, coeffs=coeffs, residual=resid)


def fit_general(theta, values, weights=None, m_max=4):
    r"""Full Fourier fit of every component, to test which terms vanish.

    Fits :math:`v_c(\theta) = \sum_{m=0}^{M} a_{c,m}\cos m\theta
    + \sum_{m=1}^{M} b_{c,m}\sin m\theta` (plain Fourier coefficients, no
    factor 2) by weighted least squares, independently per component.

    Parameters
    ----------
    theta : array_like, shape (..., k)
    values : array_like, shape (..., k, c)
    weights : array_like, shape (..., k), optional
    m_max : int
        Highest order *M*.

    Returns
    -------
    dict
        ``{"cos": (..., c, M+1), "sin": (..., c, M+1)}`` with
        ``sin[..., 0] == 0``; NaN for rank-deficient bins.
    """
    theta = np.asarray(theta, dtype=float)
    values = np.asarray(values, dtype=float)
    m = np.arange(m_max + 1)
    cos = np.cos(theta[..., None] * m)
    sin = np.sin(theta[..., None] * m[1:])
    design = np.concatenate([cos, sin], axis=-1)[..., None, :]   # (..., k, 1, p)
    data = values[..., :, None, :]                                # (..., k, 1, c)
    coef, _ = _weighted_lstsq(design, data, _default_weights(theta, weights))
    coef = np.swapaxes(coef, -1, -2)                              # (..., c, p)
    a = coef[..., : m_max + 1]
    b = np.concatenate([np.zeros_like(a[..., :1]), coef[..., m_max + 1:]], axis=-1)
    return {"cos": a, "sin": b}


def fit_amplitude(model, data, se=None):
    r"""Fit one overall amplitude, as the paper does for the dipole magnitude.

    Minimises :math:`\chi^2(a) = \sum_k ((d_k - a\,m_k)/s_k)^2` over all
    entries (any shape, flattened); non-finite entries are ignored.

    Parameters
    ----------
    model, data : array_like
        Same shape.
    se : array_like, optional
        Standard errors of ``data``; None means unweighted (``s_k = 1``).

    Returns
    -------
    a : float
        :math:`a = \sum m d / s^2 \,/\, \sum m^2/s^2`.
    a_se : float
        Standard error of *a*: :math:`(\sum m^2/s^2)^{-1/2}` when ``se`` is
        given, otherwise estimated from the scatter of the residuals.
    """
    model = np.asarray(model, dtype=float).ravel()
    data = np.asarray(data, dtype=float).ravel()
    s = np.ones_like(data) if se is None else np.broadcast_to(
        np.asarray(se, dtype=float), data.shape).ravel()
    ok = np.isfinite(model) & np.isfinite(data) & np.isfinite(s) & (s > 0)
    m, d, s = model[ok], data[ok], s[ok]
    smm = np.sum((m / s) ** 2)
    if m.size == 0 or smm == 0:
        return np.nan, np.nan
    a = np.sum(m * d / s ** 2) / smm
    if se is not None:
        return float(a), float(1.0 / np.sqrt(smm))
    dof = max(m.size - 1, 1)
    return float(a), float(np.sqrt(np.sum((d - a * m) ** 2) / dof / smm))
