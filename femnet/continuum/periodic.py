r"""Green's function of an isotropic elastic sheet in a periodic box.

A unit *physical* point force :math:`\mathbf F` at the origin and all its
periodic images, balanced by the equal and opposite force spread evenly over
the box (body force :math:`-\mathbf F/A`, :math:`A = L_x L_y`), with zero
mean displacement: the continuum counterpart of femnet's periodic problems
(:mod:`femnet.greens`).  Navier's equation

.. math::

    \mu\nabla^2\mathbf u + (\mu+\lambda)\nabla(\nabla\cdot\mathbf u)
    = -\mathbf F\Big(\sum_{\mathbf n}\delta(\mathbf x - \mathbf n\cdot\mathbf W) - \frac1A\Big)

(:math:`\lambda = 2\mu\nu/(1-\nu)`, 2D Poisson ratio :math:`\nu`) has the
Fourier series, over reciprocal vectors :math:`\mathbf k = 2\pi(m_x/L_x, m_y/L_y) \ne 0`,

.. math::

    \mathbf u(\mathbf x) = \frac1A\sum_{\mathbf k\ne0} e^{i\mathbf k\cdot\mathbf x}
    \Big[\frac{1}{\mu k^2}\mathbf I + \beta\frac{\mathbf k\mathbf k}{k^4}\Big]\mathbf F,
    \qquad \beta = \frac{1}{2\mu+\lambda} - \frac1\mu ,

(the :math:`\mathbf k = 0` term is exactly what the counter-force and the zero
mean remove).  It converges only conditionally (log-singular at the source),
so it is summed by an **Ewald split** with width ``a``: the Fourier terms get
the smooth cut-offs :math:`e^{-\chi}` (on :math:`1/k^2`) and
:math:`e^{-\chi}(1+\chi)` (on :math:`\mathbf k\mathbf k/k^4`),
:math:`\chi = k^2a^2/2`, and converge like a Gaussian; the remainder is, for
every image at distance :math:`r`, :math:`s = r^2/2a^2`, in closed form

.. math::

    \mathbf u_R = \frac{1}{4\pi}\Big[\big(\tfrac1\mu+\tfrac\beta2\big)E_1(s)\,\mathbf I
    - \beta e^{-s}\,\hat{\mathbf r}\hat{\mathbf r}\Big]\mathbf F
    - \frac{a^2}{2\mu A}\mathbf F

(inverse transforms of :math:`(1-e^{-\chi})/k^2` and of
:math:`(1-e^{-\chi}(1+\chi))k_ik_j/k^4`; the constant is their mean over the
box, the :math:`k\to0` limit, removed to keep the mean displacement zero).  It
decays like :math:`e^{-s}`, so a few images suffice.  Near the source
:math:`\mathbf u_R` is the 2D Kelvin solution
:math:`\frac{1}{4\pi\mu(\lambda+2\mu)}[-(\lambda+3\mu)\ln r\,\mathbf I
+ (\lambda+\mu)\hat{\mathbf r}\hat{\mathbf r}]\mathbf F` plus a constant.
The result does not depend on ``a`` (tested to 1e-12), and it is checked against
an independent scikit-fem periodic P2 model (``tests/test_continuum_periodic.py``).

Counter-force and images bias the far field: the uniform body force adds a
displacement growing like :math:`r^2/A` about the source, and the images
make the field anisotropic (square symmetry) and flatten it towards the box
edge, where by symmetry the gradient along the edge normal vanishes.  At
:math:`r = W/4` in a square box the isotropic mode :math:`g^{(r)}_0` differs
from the infinite-sheet Kelvin value by a few per cent of the Kelvin
:math:`g^{(f)}_0`, near :math:`W/2` by order one (``docs/greens.md``).
"""

import numpy as np

from femnet.continuum.greens import check_params, lame_lambda
from femnet.errors import FemnetError

#: Gaussian tail kept in both sums: exp(-TAIL) ~ 2e-16
TAIL = 36.0


def _box(box):
    b = np.broadcast_to(np.asarray(box, dtype=float), (2,)).copy()
    if not np.all(np.isfinite(b)) or np.any(b <= 0):
        raise FemnetError(f"periodic box sides must be positive (got {b.tolist()})")
    return b


def periodic_greens(x, box, nu, mu=1.0, split=None, chunk=4096):
    r"""Displacement tensor of the periodic, force-balanced point force.

    Parameters
    ----------
    x : array_like, shape (..., 2)
        field points relative to the source (any image; reduced to the minimum
        image internally).  Not at the source or its images.
    box : float or (2,) float
        box sides ``(Lx, Ly)``.
    nu : float
        2D Poisson ratio, in (-1, 1).
    mu : float
        shear modulus.
    split : float, optional
        Ewald width ``a`` (default ``min(box) / 8``); the result does not depend on it.
    chunk : int
        points per vectorised batch (memory: ``chunk x`` number of reciprocal vectors).

    Returns
    -------
    G : ndarray, shape (..., 2, 2)
        ``G[..., i, j]`` displacement component *i* for a unit force along *j*.
    """
    from scipy.special import exp1

    check_params(nu, mu=mu)
    box = _box(box)
    a = float(np.min(box) / 8 if split is None else split)
    if not a > 0:
        raise FemnetError(f"Ewald split must be positive (got {a})")
    x = np.asarray(x, dtype=float)
    shape = x.shape[:-1]
    x = x.reshape(-1, 2)
    x = x - box * np.round(x / box)
    lam = lame_lambda(mu, nu)
    beta = 1.0 / (2 * mu + lam) - 1.0 / mu
    area = float(box[0] * box[1])
    # reciprocal vectors with exp(-k^2 a^2 / 2) > exp(-TAIL)
    kmax = np.sqrt(2 * TAIL) / a
    mx = np.arange(-int(np.ceil(kmax * box[0] / (2 * np.pi))), int(np.ceil(kmax * box[0] / (2 * np.pi))) + 1)
    my = np.arange(-int(np.ceil(kmax * box[1] / (2 * np.pi))), int(np.ceil(kmax * box[1] / (2 * np.pi))) + 1)
    k = np.stack(np.meshgrid(2 * np.pi * mx / box[0], 2 * np.pi * my / box[1], indexing="ij"), -1).reshape(-1, 2)
    k2 = np.sum(k * k, axis=1)
    keep = (k2 > 0) & (k2 * a * a / 2 <= TAIL)
    k, k2 = k[keep], k2[keep]
    chi = k2 * a * a / 2
    iso = np.exp(-chi) / (mu * k2) / area                                    # (M,)
    dev = beta * np.exp(-chi) * (1 + chi) / k2 ** 2 / area
    kk = k[:, :, None] * k[:, None, :]                                       # (M, 2, 2)
    Mk = iso[:, None, None] * np.eye(2) + dev[:, None, None] * kk
    # real-space images: all with distance < a sqrt(2 TAIL) of a minimum-image point
    reach = a * np.sqrt(2 * TAIL) + 0.5 * np.hypot(*box)
    px, py = (int(np.ceil(reach / box[0])), int(np.ceil(reach / box[1])))
    imgs = np.stack(np.meshgrid(np.arange(-px, px + 1) * box[0], np.arange(-py, py + 1) * box[1],
                                indexing="ij"), -1).reshape(-1, 2)
    out = np.empty((len(x), 2, 2))
    for s in range(0, len(x), chunk):
        xs = x[s:s + chunk]
        c = np.cos(xs @ k.T)                                                 # (P, M)
        G = np.einsum("pm,mij->pij", c, Mk)
        d = xs[:, None, :] - imgs[None]                                      # (P, I, 2)
        r2 = np.sum(d * d, axis=-1)
        if np.any(r2 == 0):
            raise FemnetError("periodic Green's function evaluated at the source")
        sv = r2 / (2 * a * a)
        near = sv < TAIL
        e1 = np.where(near, exp1(np.where(near, sv, 1.0)), 0.0)
        ex = np.where(near, np.exp(-sv), 0.0)
        rr = d[..., :, None] * d[..., None, :] / r2[..., None, None]
        G += ((1 / mu + beta / 2) * e1.sum(1))[:, None, None] * np.eye(2) / (4 * np.pi)
        G -= beta * np.einsum("pi,pijk->pjk", ex, rr) / (4 * np.pi)
        G -= a * a / (2 * mu * area) * np.eye(2)
        out[s:s + chunk] = G
    return out.reshape(shape + (2, 2))


def kelvin(x, nu, mu=1.0):
    r"""Infinite-sheet 2D Kelvin solution (additive constant: 0 at ``r = 1``), (..., 2, 2)."""
    check_params(nu, mu=mu)
    lam = lame_lambda(mu, nu)
    x = np.asarray(x, dtype=float)
    r = np.hypot(x[..., 0], x[..., 1])
    rr = x[..., :, None] * x[..., None, :] / (r * r)[..., None, None]
    pre = 1 / (4 * np.pi * mu * (lam + 2 * mu))
    return pre * (-(lam + 3 * mu) * np.log(r)[..., None, None] * np.eye(2) + (lam + mu) * rr)


def periodic_g_modes(r, box, nu, mu=1.0, mu_aff=1.0, nt=64, n_orient=32, ms=(0, 2, 4)):
    r"""Angular modes of the periodic Green's function for a randomly oriented axis ``n``.

    The network's axis ``n`` is isotropically distributed relative to the box,
    so the continuum prediction for the binned modes is the orientation
    average of the n-frame tensor :math:`R(-\phi)\,G(R(\phi)\mathbf x')\,R(\phi)`
    (``n_orient`` angles over [0, pi); G(-x) = G(x)), fitted per radius with the
    data's own :func:`~femnet.analysis.modes.fit_monopole` on ``nt`` angles.

    Returns dict ``"g_r_0"``, ``"g_f_2"``, ... -> (len(r),) in units of
    ``mu_aff / f`` (as the ensemble modes), plus ``"resid"``.
    """
    from femnet.analysis.modes import fit_monopole, rotation

    r = np.atleast_1d(np.asarray(r, dtype=float))
    theta = (np.arange(nt) + 0.5) * (2 * np.pi / nt)
    phis = (np.arange(n_orient) + 0.5) * (np.pi / n_orient)
    xp = np.stack([r[:, None] * np.cos(theta), r[:, None] * np.sin(theta)], -1)   # (nr, nt, 2)
    Gn = np.zeros(xp.shape[:2] + (2, 2))
    for phi in phis:                       # a handful of orientations, each vectorised
        Rm = rotation(phi)
        G = periodic_greens(xp @ Rm.T, box, nu, mu)
        Gn += np.einsum("ba,...bc,cd->...ad", Rm, G, Rm)
    Gn *= mu_aff / n_orient
    fit = fit_monopole(np.broadcast_to(theta, xp.shape[:2]), Gn, ms=ms)
    out = {f"{name}_{m}": c[..., i] for name, c in fit.coeffs.items() for i, m in enumerate(fit.ms)}
    out["resid"] = fit.residual
    return out


def periodic_energy_density(r, box, nu, mu=1.0, nt=32, n_orient=8, h=1e-4):
    r"""Ring-averaged elastic energy density of the periodic unit point force.

    :math:`e = \tfrac12\lambda(\mathrm{tr}\,\varepsilon)^2 + \mu\,\varepsilon:\varepsilon`
    of :func:`periodic_greens` (strain by central differences of step ``h r``),
    averaged over ``nt`` angles on the ring of radius ``r`` and ``n_orient``
    orientations of the force relative to the box (the orientation average
    makes forces along and perpendicular to n equivalent).  Comparable, for
    f = 1 and without free parameter, with the networks' energy per area per
    source ``rhoE`` away from the source.  Returns (len(r),).
    """
    from femnet.analysis.modes import rotation

    check_params(nu, mu=mu)
    lam = lame_lambda(mu, nu)
    r = np.atleast_1d(np.asarray(r, dtype=float))
    theta = (np.arange(nt) + 0.5) * (2 * np.pi / nt)
    xp = np.stack([r[:, None] * np.cos(theta), r[:, None] * np.sin(theta)], -1)   # (nr, nt, 2)
    step = (h * r)[:, None, None]
    out = np.zeros(len(r))
    for phi in (np.arange(n_orient) + 0.5) * (np.pi / n_orient):
        Rm = rotation(phi)
        x = xp @ Rm.T
        f = Rm[:, 0]
        grad = np.stack([(periodic_greens(x + step * e, box, nu, mu) - periodic_greens(x - step * e, box, nu, mu))
                         @ f / (2 * step) for e in np.eye(2)], axis=-1)            # (nr, nt, i, k) = du_i/dx_k
        eps = 0.5 * (grad + np.swapaxes(grad, -1, -2))
        tr = eps[..., 0, 0] + eps[..., 1, 1]
        out += np.mean(0.5 * lam * tr ** 2 + mu * np.sum(eps * eps, axis=(-1, -2)), axis=1)
    return out / n_orient
