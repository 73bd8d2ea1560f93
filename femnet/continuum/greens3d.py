r"""Green's function of an isotropic elastic solid in a periodic 3D box.

The 3D counterpart of :mod:`femnet.continuum.periodic`: a unit point force
:math:`\mathbf F` at the origin and all its periodic images, balanced by the
uniform body force :math:`-\mathbf F/V` (:math:`V = W_xW_yW_z`), with zero
mean displacement.  Navier's equation
:math:`G\nabla^2\mathbf u + \frac{G}{1-2\nu}\nabla(\nabla\cdot\mathbf u)
= -\mathbf F(\sum_{\mathbf n}\delta(\mathbf x - \mathbf n\cdot\mathbf W) - 1/V)`
(shear modulus ``G``, 3D Poisson ratio :math:`\nu\in(-1, 1/2)`) has the
Fourier series over :math:`\mathbf k = 2\pi(m_x/W_x, m_y/W_y, m_z/W_z)\ne0`

.. math::

    \mathbf u(\mathbf x) = \frac1V\sum_{\mathbf k\ne0} e^{i\mathbf k\cdot\mathbf x}\,
    \frac{1}{Gk^2}\Big[\mathbf I - \alpha\frac{\mathbf k\mathbf k}{k^2}\Big]\mathbf F,
    \qquad \alpha = \frac{1}{2(1-\nu)} ,

which converges only conditionally (like :math:`1/r` at the source).  It is
summed by an **Ewald split** of width ``a`` (:math:`\chi = k^2a^2/2`):
the Fourier terms get :math:`e^{-\chi}` on :math:`1/k^2` and
:math:`e^{-\chi}(1+\chi)` on :math:`\mathbf k\mathbf k/k^4` (Gaussian
convergence), and the remainder is summed over real-space images, each in
closed form (:math:`w = r/(\sqrt2 a)`):

.. math::

    \mathbf G_R(\mathbf r) = \frac1G\Big[\frac{\operatorname{erfc}w}{4\pi r}\big(1 - \tfrac\alpha2\big)\mathbf I
    + \alpha\Big(\frac{\operatorname{erfc}w}{8\pi r}
    + \frac{e^{-w^2}}{8\pi a}\sqrt{\frac2\pi}\Big)\hat{\mathbf r}\hat{\mathbf r}\Big]
    - \frac{a^2}{2GV}\mathbf I .

Derivation: :math:`(1-e^{-\chi})/k^2` is the transform of
:math:`\operatorname{erfc}(w)/(4\pi r)`; with :math:`s = a^2/2`,
:math:`(1 - e^{-sk^2}(1+sk^2))/k^4 = \int_0^s s' e^{-s'k^2}ds'` is the
transform of a radial :math:`\phi` with
:math:`\phi'(r) = -\operatorname{erfc}(w)/(8\pi)`, and
:math:`k_ik_j\hat\phi \leftrightarrow -\partial_i\partial_j\phi =
-(\phi''-\phi'/r)\hat r_i\hat r_j - (\phi'/r)\delta_{ij}`.  The constant is
the mean of the real-space sum over the box (the :math:`k\to0` limit
:math:`a^2/2` of :math:`(1-e^{-\chi})/k^2`; the ``kk`` part has zero mean),
removed to keep the mean displacement zero.  For :math:`a\to\infty` the
image term is the Kelvin solution
:math:`\frac{(3-4\nu)\mathbf I + \hat{\mathbf r}\hat{\mathbf r}}{16\pi G(1-\nu)r}`
(:func:`kelvin3d`).

Truncation: both sums keep terms down to :math:`e^{-\text{tail}}`
(``tail = 36``, ~2e-16 of the leading term): reciprocal vectors with
:math:`\chi\le` tail, images with :math:`w^2\le` tail.  The result does not
depend on ``a`` (tested to 1e-13 relative); ``docs/3d.md`` tabulates the error
against ``tail`` (the number of terms) at the distances used.
"""

import numpy as np
from scipy.special import erfc

from femnet.errors import FemnetError

#: Gaussian tail kept in both sums: exp(-TAIL) ~ 2e-16
TAIL = 36.0


def check_params3d(nu, mu=1.0):
    """Validate 3D isotropic parameters: ``nu`` in (-1, 1/2), ``mu`` (shear modulus) > 0."""
    if not np.isfinite(nu) or not -1.0 < nu < 0.5:
        raise FemnetError(f"3D Poisson ratio nu must lie in (-1, 1/2), got {nu}")
    if not np.isfinite(mu) or mu <= 0:
        raise FemnetError(f"shear modulus mu must be positive, got {mu}")


def _box3(box):
    b = np.broadcast_to(np.asarray(box, dtype=float), (3,)).copy()
    if not np.all(np.isfinite(b)) or np.any(b <= 0):
        raise FemnetError(f"periodic box sides must be positive (got {b.tolist()})")
    return b


def kelvin3d(x, nu, mu=1.0):
    r"""Free-space Kelvin solution :math:`\frac{(3-4\nu)I + \hat r\hat r}{16\pi\mu(1-\nu)r}`, (..., 3, 3)."""
    check_params3d(nu, mu)
    x = np.asarray(x, dtype=float)
    r = np.linalg.norm(x, axis=-1)
    if np.any(r == 0):
        raise FemnetError("Kelvin solution evaluated at the source")
    rr = x[..., :, None] * x[..., None, :] / (r * r)[..., None, None]
    return ((3 - 4 * nu) * np.eye(3) + rr) / (16 * np.pi * mu * (1 - nu) * r[..., None, None])


def reciprocal_vectors(box, a, tail=TAIL):
    """(M, 3) reciprocal vectors ``k != 0`` with ``k^2 a^2 / 2 <= tail``."""
    kmax = np.sqrt(2 * tail) / a
    ms = [np.arange(-int(np.ceil(kmax * w / (2 * np.pi))), int(np.ceil(kmax * w / (2 * np.pi))) + 1)
          for w in box]
    k = np.stack(np.meshgrid(*[2 * np.pi * m / w for m, w in zip(ms, box)], indexing="ij"), -1).reshape(-1, 3)
    k2 = np.sum(k * k, axis=1)
    return k[(k2 > 0) & (k2 * a * a / 2 <= tail)]


def image_shifts(box, a, tail=TAIL):
    """(I, 3) image translations within ``a sqrt(2 tail)`` of a minimum-image point."""
    reach = a * np.sqrt(2 * tail) + 0.5 * np.linalg.norm(box)
    p = [int(np.ceil(reach / w)) for w in box]
    g = np.meshgrid(*[np.arange(-q, q + 1) * w for q, w in zip(p, box)], indexing="ij")
    imgs = np.stack(g, -1).reshape(-1, 3)
    return imgs[np.linalg.norm(imgs, axis=1) <= reach + 0.5 * np.linalg.norm(box)]


def periodic_greens3d(x, box, nu, mu=1.0, split=None, chunk=1024, tail=TAIL):
    r"""Displacement tensor of the periodic, force-balanced 3D point force.

    Parameters
    ----------
    x : array_like, shape (..., 3)
        field points relative to the source (any image; reduced to the
        minimum image).  Not at the source or its images.
    box : float or (3,) float
        box sides ``(Wx, Wy, Wz)``.
    nu : float
        3D Poisson ratio in (-1, 1/2).
    mu : float
        shear modulus ``G``.
    split : float, optional
        Ewald width ``a`` (default ``min(box) / 6``); the result does not depend on it.
    chunk : int
        points per vectorised batch (memory ~ ``chunk x`` number of reciprocal vectors).
    tail : float
        truncation: terms below ``exp(-tail)`` of the leading one are dropped.

    Returns
    -------
    G : ndarray, shape (..., 3, 3)
        ``G[..., i, j]`` displacement component *i* for a unit force along *j*
        (symmetric, even in ``x``).
    """
    check_params3d(nu, mu)
    box = _box3(box)
    a = float(np.min(box) / 6 if split is None else split)
    if not a > 0 or not np.isfinite(a):
        raise FemnetError(f"Ewald split must be positive (got {a})")
    if not tail > 0:
        raise FemnetError(f"tail must be positive (got {tail})")
    x = np.asarray(x, dtype=float)
    if x.shape[-1:] != (3,):
        raise FemnetError(f"field points must have shape (..., 3) (got {x.shape})")
    shape = x.shape[:-1]
    x = x.reshape(-1, 3)
    x = x - box * np.round(x / box)
    alpha = 1.0 / (2.0 * (1.0 - nu))
    V = float(np.prod(box))
    k = reciprocal_vectors(box, a, tail)
    k2 = np.sum(k * k, axis=1)
    chi = k2 * a * a / 2
    iso = np.exp(-chi) / (mu * k2) / V
    dev = -alpha * np.exp(-chi) * (1 + chi) / (mu * k2 ** 2) / V
    Mk = iso[:, None, None] * np.eye(3) + dev[:, None, None] * (k[:, :, None] * k[:, None, :])
    Mk = Mk.reshape(len(k), 9)
    imgs = image_shifts(box, a, tail)
    c_iso = (1 - alpha / 2) / (4 * np.pi * mu)
    out = np.empty((len(x), 3, 3))
    for s in range(0, len(x), chunk):
        xs = x[s:s + chunk]
        G = (np.cos(xs @ k.T) @ Mk).reshape(-1, 3, 3)
        d = xs[:, None, :] - imgs[None]                                   # (P, I, 3)
        r = np.linalg.norm(d, axis=-1)
        if np.any(r == 0):
            raise FemnetError("periodic Green's function evaluated at the source")
        w2 = r * r / (2 * a * a)
        near = w2 <= tail
        rs = np.where(near, r, 1.0)
        ec = np.where(near, erfc(np.sqrt(np.where(near, w2, 0.0))) / rs, 0.0)       # erfc(w)/r
        ex = np.where(near, np.exp(-np.where(near, w2, 0.0)), 0.0)
        G += (c_iso * ec.sum(1))[:, None, None] * np.eye(3)
        coef = alpha / mu * (ec / (8 * np.pi) + ex * np.sqrt(2 / np.pi) / (8 * np.pi * a))
        dh = d / rs[..., None]
        G += np.einsum("pi,pij,pik->pjk", coef, dh, dh)
        G -= a * a / (2 * mu * V) * np.eye(3)
        out[s:s + chunk] = G
    return out.reshape(shape + (3, 3))


def fourier_greens3d(x, box, nu, mu=1.0, smooth=0.0, kmax=None):
    r"""Direct Fourier sum (no split) over ``|k| <= kmax``, each term times ``exp(-k^2 smooth^2/2)``.

    With ``smooth > 0`` this is the Green's function convolved with a
    Gaussian of width ``smooth`` (absolutely convergent; ``kmax`` defaults to
    ``sqrt(2 TAIL)/smooth``): an independent check of :func:`periodic_greens3d`.
    Memory ~ points x modes.  Returns (..., 3, 3).
    """
    check_params3d(nu, mu)
    box = _box3(box)
    if kmax is None:
        if not smooth > 0:
            raise FemnetError("fourier_greens3d needs kmax or smooth > 0")
        kmax = np.sqrt(2 * TAIL) / smooth
    x = np.asarray(x, dtype=float)
    shape = x.shape[:-1]
    x = x.reshape(-1, 3)
    k = reciprocal_vectors(box, 1.0, 0.5 * kmax * kmax)
    k2 = np.sum(k * k, axis=1)
    damp = np.exp(-k2 * smooth * smooth / 2)
    alpha = 1.0 / (2.0 * (1.0 - nu))
    V = float(np.prod(box))
    Mk = (damp / (mu * k2 * V))[:, None, None] * (np.eye(3) - alpha * k[:, :, None] * k[:, None, :]
                                                 / k2[:, None, None])
    out = np.empty((len(x), 9))
    step = max(1, 2_000_000 // max(len(k), 1))
    for s in range(0, len(x), step):
        out[s:s + step] = np.cos(x[s:s + step] @ k.T) @ Mk.reshape(-1, 9)
    return out.reshape(shape + (3, 3))


def truncation_table(box=(1.0, 1.0, 1.0), nu=0.25, tails=(4.0, 9.0, 16.0, 25.0, 36.0),
                     radii=(0.05, 0.1, 0.2, 0.3, 0.45), n_dir=8, reference_tail=81.0, seed=0):
    """Truncation error of :func:`periodic_greens3d` against ``tail`` (``docs/3d.md``).

    Field points: ``n_dir`` random directions (``seed``) at each distance in
    ``radii`` (units of ``min(box)``).  Returns a list of dicts ``tail``,
    ``n_k`` (reciprocal vectors), ``n_images``, ``error`` (largest
    ``|G - G_ref|`` over the points, relative to each point's largest ``|G_ref|``;
    ``G_ref`` with ``reference_tail``).
    """
    box = _box3(box)
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n_dir * len(radii), 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    x = np.repeat(np.asarray(radii, dtype=float) * box.min(), n_dir)[:, None] * u
    ref = periodic_greens3d(x, box, nu, tail=reference_tail)
    scale = np.abs(ref).max(axis=(1, 2))
    a = float(box.min() / 6)
    rows = []
    for tail in tails:
        G = periodic_greens3d(x, box, nu, tail=tail)
        rows.append(dict(tail=float(tail), n_k=len(reciprocal_vectors(box, a, tail)),
                         n_images=len(image_shifts(box, a, tail)),
                         error=float((np.abs(G - ref).max(axis=(1, 2)) / scale).max())))
    return rows


#: Voigt pairs of a 6 x 6 tensor (xx, yy, zz, yz, xz, xy; engineering shears), as :mod:`femnet.bulk.strain`
VOIGT3 = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))


def fourier_greens3d_tensor(x, box, C, smooth, kmax=None):
    r"""Periodic, force-balanced point force in an *anisotropic* solid: the Fourier
    sum :math:`\frac1V\sum_{\mathbf k\ne0} e^{i\mathbf k\cdot\mathbf x}\,
    \Gamma(\mathbf k)^{-1} e^{-k^2 s^2/2}`, :math:`\Gamma_{ik} = C_{ijkl}k_jk_l`
    (the acoustic tensor), over ``|k| <= kmax`` (default ``sqrt(2 TAIL)/smooth``).

    ``C`` (6, 6) Voigt stiffness (engineering shears, the order of
    :data:`VOIGT3`, e.g. a network's measured tensor); ``smooth`` the width
    ``s > 0`` of the Gaussian the point force is spread over (the field is exact
    for ``r >> s``).  For an isotropic ``C`` it is :func:`fourier_greens3d`.
    Returns (..., 3, 3), ``[..., i, j]`` component ``i`` for a unit force along ``j``.
    """
    C = np.asarray(C, dtype=float)
    if C.shape != (6, 6) or not np.all(np.isfinite(C)):
        raise FemnetError(f"C must be a finite 6 x 6 Voigt tensor (got shape {C.shape})")
    if not smooth > 0:
        raise FemnetError(f"smooth must be positive (got {smooth})")
    box = _box3(box)
    kmax = np.sqrt(2 * TAIL) / smooth if kmax is None else float(kmax)
    full = np.zeros((3, 3, 3, 3))
    for I, (i, j) in enumerate(VOIGT3):
        for J, (k, l) in enumerate(VOIGT3):
            for a, b in {(i, j), (j, i)}:
                for c, d in {(k, l), (l, k)}:
                    full[a, b, c, d] = C[I, J]
    x = np.asarray(x, dtype=float)
    shape = x.shape[:-1]
    x = x.reshape(-1, 3)
    k = reciprocal_vectors(box, 1.0, 0.5 * kmax * kmax)
    gamma = np.einsum("ijkl,qj,ql->qik", full, k, k)
    damp = np.exp(-np.sum(k * k, axis=1) * smooth * smooth / 2)
    Mk = np.linalg.inv(gamma) * (damp / float(np.prod(box)))[:, None, None]
    out = np.empty((len(x), 9))
    step = max(1, 2_000_000 // max(len(k), 1))
    for s in range(0, len(x), step):
        out[s:s + step] = np.cos(x[s:s + step] @ k.T) @ Mk.reshape(-1, 9)
    return out.reshape(shape + (3, 3))
