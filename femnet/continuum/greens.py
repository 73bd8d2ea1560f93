r"""Closed forms for a clamped isotropic elastic disc (Appendix of Head, Levine & MacKintosh 2005).

Two versions side by side:

* ``printed_*``: the Appendix *exactly as printed* (same symbols, same signs,
  literal :math:`r` in the :math:`1/r`, :math:`1/r^2` prefactors).
* ``verified_*``: our own derivation (:func:`derive_symbolic`, sympy), checked
  for Navier's equation away from the origin, :math:`u = 0` on :math:`r = R`,
  the net force through every circle, and the behaviour at the origin.

Sign convention of the verified forms
-------------------------------------
:math:`\mathbf F` is a *physical* body force: :math:`\nabla\cdot\sigma + \mathbf
F\delta(\mathbf x) = 0`, i.e. :math:`\mu\nabla^2\mathbf u +
(\mu+\lambda)\nabla(\nabla\cdot\mathbf u) = -\mathbf F\delta(\mathbf x)`, so the
displacement near the origin points along :math:`\mathbf F`.  The printed
Navier equation has :math:`+f_i\delta` on the right, i.e. its :math:`f` is
*minus* the physical force.  2D Poisson ratio :math:`\nu = \lambda/(2\mu+\lambda)`,
:math:`c_1 = (1+\nu)/(3-\nu)`, :math:`c_2 = (5+\nu)/(3-\nu)`, :math:`\rho = r/R`.

Verified monopole (unit physical force along :math:`\hat f`):

.. math::

    \mu G_{ij} = A(\rho)\delta_{ij} + B(\rho)\hat r_i\hat r_j,\quad
    A = -\frac{3-\nu}{8\pi}\Big[\ln\rho + \frac{c_1 c_2}{2}(1-\rho^2)\Big],\quad
    B = \frac{1+\nu}{8\pi}(1-\rho^2),

so :math:`g^{(r)}_0 = B`, :math:`g^{(f)}_0 = A` (:math:`\mu_{aff}/\mu = 1`).

Multipoles (filament axis :math:`\hat n = \hat x`; strengths are force x
length and force x length^2):

* dipole :math:`u^{dip} = (\hat n\cdot\nabla_{x_0}) G(\mathbf x, \mathbf x_0)\hat n|_{x_0=0}`
  = limit of :math:`+\hat n` at :math:`+\tfrac\varepsilon2\hat n` and :math:`-\hat n`
  at :math:`-\tfrac\varepsilon2\hat n`, divided by :math:`\varepsilon` (extensile);
* quadrupole :math:`u^{quad} = (\hat n\cdot\nabla_{x_0})^2 G\hat n|_{x_0=0}`
  = limit of :math:`\hat n` at :math:`\pm\varepsilon\hat n`, :math:`-2\hat n` at 0,
  divided by :math:`\varepsilon^2` (an extensile and a contractile dipole aligned
  along their axis, the paper's averaged "dipole" field).

``exact`` multipoles keep the boundary clamped (source moved inside a fixed
disc: singular Kelvin part plus a regular polynomial correction);
``naive`` ones differentiate the centred monopole, as the Appendix does,
which moves the boundary with the source.
"""

from __future__ import annotations

import numpy as np

from femnet.errors import FemnetError

__all__ = [
    "check_params", "lame_lambda", "c1", "c2",
    "printed_monopole", "printed_g_modes", "printed_dipole", "printed_quadrupole",
    "printed_h_modes",
    "verified_monopole", "verified_g_modes", "verified_dipole", "verified_quadrupole",
    "verified_h_modes", "derive_symbolic",
]


def check_params(nu, R=1.0, mu=1.0):
    """Validate 2D elastic parameters; raise :class:`FemnetError` otherwise.

    The 2D Poisson ratio of a stable isotropic sheet lies in (-1, 1).
    """
    if not np.isfinite(nu) or not -1.0 < nu < 1.0:
        raise FemnetError(f"2D Poisson ratio nu must lie in (-1, 1), got {nu}")
    if not np.isfinite(R) or R <= 0:
        raise FemnetError(f"disc radius R must be positive, got {R}")
    if not np.isfinite(mu) or mu <= 0:
        raise FemnetError(f"shear modulus mu must be positive, got {mu}")


def lame_lambda(mu, nu):
    r"""Lame :math:`\lambda = 2\mu\nu/(1-\nu)` from the 2D Poisson ratio."""
    return 2.0 * mu * nu / (1.0 - nu)


def c1(nu):
    """Appendix constant c_1 = (1+nu)/(3-nu)."""
    return (1.0 + nu) / (3.0 - nu)


def c2(nu):
    """Appendix constant c_2 = (5+nu)/(3-nu)."""
    return (5.0 + nu) / (3.0 - nu)


def _polar(x, y):
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    r = np.hypot(x, y)
    return x, y, r


# --------------------------------------------------------------------------
# (a) The Appendix exactly as printed (f: the printed force, f = 1, f_hat = x)
# --------------------------------------------------------------------------

def printed_monopole(x, y, R, nu, mu=1.0):
    r"""Printed :math:`u^{mono}` as a tensor, f = 1.

    Returns
    -------
    ndarray, shape x.shape + (2, 2)
        ``G[..., i, j]``: component *i* for printed force :math:`\hat f = \hat e_j`,
        :math:`\frac{1}{8\pi\mu}\{4\hat f\ln\rho - 4c_1\hat r\hat r\hat f
        + c_2\rho^{-2}[2\hat r\hat r\hat f - \hat f] - \rho^2[2\hat r\hat r\hat f - c_2\hat f]\}`.
    """
    x, y, r = _polar(x, y)
    rho = r / R
    rh = np.stack([x / r, y / r], axis=-1)
    rr = rh[..., :, None] * rh[..., None, :]
    d = np.eye(2)
    k1, k2 = c1(nu), c2(nu)
    ln = np.log(rho)[..., None, None]
    m2 = (rho ** -2)[..., None, None]
    p2 = (rho ** 2)[..., None, None]
    return (4 * d * ln - 4 * k1 * rr + k2 * m2 * (2 * rr - d) - p2 * (2 * rr - k2 * d)) / (8 * np.pi * mu)


def printed_g_modes(r, R, nu, mu=1.0, mu_aff=1.0):
    """Printed eq. (ctm_gr0) and the next one: returns ``(g_r_0, g_f_0)``."""
    rho = np.asarray(r, dtype=float) / R
    k1, k2 = c1(nu), c2(nu)
    pre = mu_aff / (8 * np.pi * mu)
    return (pre * (-4 * k1 + 2 * k2 * rho ** -2 - 2 * rho ** 2),
            pre * (4 * np.log(rho) - k2 * rho ** -2 + k2 * rho ** 2))


def _printed_terms(x, y, R, nu):
    """Common pieces of the printed multipoles: ``r``, ``r_hat``, ``f_hat = x_hat``,
    ``r_hat . f_hat``, ``c1``, ``c2``, ``(r/R)^-2``, ``(r/R)^2`` (broadcast over components)."""
    x, y, r = _polar(x, y)
    rho = r / R
    rh = np.stack([x / r, y / r], axis=-1)
    return (r, rh, np.array([1.0, 0.0]), (x / r)[..., None], c1(nu), c2(nu),
            (rho ** -2)[..., None], (rho ** 2)[..., None])


def printed_dipole(x, y, R, nu, mu=1.0):
    """Printed :math:`u^{dip}` for f = 1, f_hat = n = x_hat; shape x.shape + (2,)."""
    r, rh, fh, rf, k1, k2, m2, p2 = _printed_terms(x, y, R, nu)
    br = (rh * (4 * k1 - 2 * k2 * m2 + 2 * p2)
          + 8 * rh * rf ** 2 * (k2 * m2 - k1)
          + 2 * fh * rf * (2 * (k1 - 1) - 2 * k2 * m2 - (k2 - 1) * p2))
    return br / (8 * np.pi * mu * r[..., None])


def printed_quadrupole(x, y, R, nu, mu=1.0):
    """Printed :math:`u^{quad}` for f = 1, f_hat = n = x_hat; shape x.shape + (2,)."""
    r, rh, fh, rf, k1, k2, m2, p2 = _printed_terms(x, y, R, nu)
    br = (fh * (4 * (2 * k1 - 1) - 6 * k2 * m2 + 2 * (2 - k2) * p2)
          + 24 * rh * rf * (k2 * m2 - k1)
          + 8 * fh * rf ** 2 * (1 - 2 * k1 + 3 * k2 * m2)
          + 16 * rh * rf ** 3 * (2 * k1 - 3 * k2 * m2))
    return br / (8 * np.pi * mu * (r ** 2)[..., None])


def printed_h_modes(r, R, nu, mu=1.0, mu_aff=1.0):
    r"""Printed :math:`h^{(r)}_0, h^{(r)}_2, h^{(f)}_0, h^{(f)}_2`.

    Returns a dict with keys ``h_r_0, h_r_2, h_n_0, h_n_2`` (``h_n`` is the
    Appendix's :math:`h^{(f)}`), literal :math:`1/r^2` prefactor, f = 1.
    """
    r = np.asarray(r, dtype=float)
    rho = r / R
    k1, k2 = c1(nu), c2(nu)
    a = mu_aff / (np.pi * mu) / r ** 2
    return {"h_r_0": a * (-k1),
            "h_r_2": a / 2 * (2 * k1 - 3 * k2 * rho ** -2),
            "h_n_0": a / 4 * (3 * k2 * rho ** -2 + (2 - k2) * rho ** 2),
            "h_n_2": a / 4 * (1 - 2 * k1 + 3 * k2 * rho ** -2)}


# --------------------------------------------------------------------------
# (b) Verified closed forms (derive_symbolic reproduces every line below)
# --------------------------------------------------------------------------

def _AB(rho, nu):
    """mu * (A, B) of the verified monopole."""
    A = -(3 - nu) / (8 * np.pi) * (np.log(rho) + 0.5 * c1(nu) * c2(nu) * (1 - rho ** 2))
    B = (1 + nu) / (8 * np.pi) * (1 - rho ** 2)
    return A, B


def verified_monopole(x, y, R, nu, mu=1.0):
    r"""Verified clamped-disc Green's tensor for a unit physical force.

    Returns
    -------
    ndarray, shape x.shape + (2, 2)
        :math:`G_{ij} = [A\delta_{ij} + B\hat r_i\hat r_j]/\mu`.
    """
    x, y, r = _polar(x, y)
    A, B = _AB(r / R, nu)
    rh = np.stack([x / r, y / r], axis=-1)
    return (A[..., None, None] * np.eye(2)
            + B[..., None, None] * rh[..., :, None] * rh[..., None, :]) / mu


def verified_g_modes(r, R, nu, mu=1.0, mu_aff=1.0):
    """Verified ``(g_r_0, g_f_0)`` = mu_aff * (B, A) / mu; all other g modes vanish."""
    A, B = _AB(np.asarray(r, dtype=float) / R, nu)
    return mu_aff * B / mu, mu_aff * A / mu


def _kelvin_derivs(X, Y, nu):
    """d/dx and d^2/dx^2 of the Kelvin field mu*K.n for n = x (unit disc units)."""
    r2 = X * X + Y * Y
    k = 1.0 / (8 * np.pi)
    dKx = k * (-(3 - nu) * X / r2 + (1 + nu) * (2 * X / r2 - 2 * X ** 3 / r2 ** 2))
    dKy = k * (1 + nu) * (Y / r2 - 2 * X * X * Y / r2 ** 2)
    d2Kx = k * (-(3 - nu) * (1 / r2 - 2 * X * X / r2 ** 2)
                + (1 + nu) * (2 / r2 - 10 * X * X / r2 ** 2 + 8 * X ** 4 / r2 ** 3))
    d2Ky = k * (1 + nu) * (-6 * X * Y / r2 ** 2 + 8 * X ** 3 * Y / r2 ** 3)
    return (dKx, dKy), (d2Kx, d2Ky)


def verified_dipole(x, y, R, nu, mu=1.0, kind="exact"):
    r"""Verified unit force-dipole field along :math:`\hat n = \hat x`.

    Parameters
    ----------
    kind : {"exact", "naive"}
        ``exact``: clamped boundary kept fixed, :math:`-\partial_x K + W_1`;
        ``naive``: :math:`-\partial_x` of the centred clamped monopole.

    Returns
    -------
    ndarray, shape x.shape + (2,)
    """
    X = np.asarray(x, dtype=float) / R
    Y = np.asarray(y, dtype=float) / R
    (dKx, dKy), _ = _kelvin_derivs(X, Y, nu)
    q = 8 * np.pi * (3 - nu)
    if kind == "exact":
        wx = X * (2 * nu * (nu + 1) * X ** 2 + 6 * (nu + 1) * Y ** 2 - 3 * nu ** 2 + 4 * nu - 9) / q
        wy = -Y * (1 + nu) * (6 * X ** 2 + 2 * nu * Y ** 2 - nu - 3) / q
    elif kind == "naive":
        # -d/dx of the regular part H0 of the centred monopole
        wx = -((1 + nu) * (5 + nu) / (8 * np.pi * (3 - nu)) - (1 + nu) / (4 * np.pi)) * X
        wy = (1 + nu) / (8 * np.pi) * Y
    else:
        raise ValueError(f"kind must be 'exact' or 'naive', got {kind!r}")
    return np.stack([-dKx + wx, -dKy + wy], axis=-1) / (mu * R)


def verified_quadrupole(x, y, R, nu, mu=1.0, kind="exact"):
    r"""Verified unit quadrupole field :math:`(\hat n\cdot\nabla_{x_0})^2 G\hat n`.

    Parameters
    ----------
    kind : {"exact", "naive"}
        ``exact``: :math:`\partial_x^2 K + W_2` with :math:`W_2` regular and
        :math:`W_2 = -\partial_x^2 K` on the clamped circle; ``naive``:
        :math:`\partial_x^2` of the centred clamped monopole.

    Returns
    -------
    ndarray, shape x.shape + (2,)
    """
    X = np.asarray(x, dtype=float) / R
    Y = np.asarray(y, dtype=float) / R
    _, (d2Kx, d2Ky) = _kelvin_derivs(X, Y, nu)
    n = nu
    if kind == "exact":
        X2, Y2 = X * X, Y * Y
        wx = (5 * n * n * X2 * X2 - 6 * n * n * X2 * Y2 - 9 * n * n * X2 - 3 * n * n * Y2 * Y2
              + 3 * n * n * Y2 + 3 * n * n + 6 * n * X2 * X2 + 12 * n * X2 * Y2 - 2 * n * X2
              - 10 * n * Y2 * Y2 - 2 * n * Y2 + 2 * n + X2 * X2 + 18 * X2 * Y2 - 9 * X2
              - 7 * Y2 * Y2 + 11 * Y2 - 1) / (8 * np.pi * (3 - n))
        wy = -X * Y * (1 + n) * (2 * n * X2 + 6 * n * Y2 - 3 * n + 10 * X2 - 2 * Y2 - 7) / (4 * np.pi * (3 - n))
    elif kind == "naive":
        wx = np.full_like(X, (1 + n) * (3 * n - 1) / (8 * np.pi * (3 - n)))
        wy = np.zeros_like(X)
    else:
        raise ValueError(f"kind must be 'exact' or 'naive', got {kind!r}")
    return np.stack([d2Kx + wx, d2Ky + wy], axis=-1) / (mu * R * R)


def verified_h_modes(r, R, nu, mu=1.0, mu_aff=1.0, kind="exact"):
    r"""h modes of the verified unit quadrupole field (the averaged dipole response).

    With :math:`u = h^{(r)}\hat r(\hat r\cdot\hat n) + h^{(n)}\hat n` and
    :math:`h = h_0 + 2h_2\cos 2\theta` (all other modes vanish):

    exact (clamped), :math:`\rho = r/R`, times :math:`\mu_{aff}/(\mu R^2)`:

    .. math::

        h^{(r)}_0 &= \frac{(1+\nu)(1-\rho^2)[4(1+\nu)\rho^4-(3-\nu)(1+\rho^2)]}{4\pi(3-\nu)\rho^2},\\
        h^{(r)}_2 &= \frac{(1+\nu)(1-\rho^6)}{4\pi\rho^2},\\
        h^{(n)}_0 &= -\frac{(1+\nu)(1-\rho^2)[(3\nu+7)\rho^2+1-3\nu]}{8\pi(3-\nu)},\\
        h^{(n)}_2 &= -\frac{(1-\rho^2)[2(1+\nu)(3\nu+7)\rho^4+(3\nu-1)(3-\nu)(1+\rho^2)]}{16\pi(3-\nu)\rho^2};

    naive: :math:`h^{(r)}_0 = -h^{(r)}_2 = -(1+\nu)/(4\pi\rho^2)`,
    :math:`h^{(n)}_0 = (1+\nu)(3\nu-1)/(8\pi(3-\nu))`,
    :math:`h^{(n)}_2 = -(3\nu-1)/(16\pi\rho^2)`.

    Returns
    -------
    dict
        Keys ``h_r_0, h_r_2, h_n_0, h_n_2``.
    """
    p = np.asarray(r, dtype=float) / R
    s = mu_aff / (mu * R * R)
    n = nu
    if kind == "exact":
        out = {"h_r_0": (1 + n) * (1 - p ** 2) * (4 * (1 + n) * p ** 4 - (3 - n) * (1 + p ** 2))
               / (4 * np.pi * (3 - n) * p ** 2),
               "h_r_2": (1 + n) * (1 - p ** 6) / (4 * np.pi * p ** 2),
               "h_n_0": -(1 + n) * (1 - p ** 2) * ((3 * n + 7) * p ** 2 + 1 - 3 * n) / (8 * np.pi * (3 - n)),
               "h_n_2": -(1 - p ** 2) * (2 * (1 + n) * (3 * n + 7) * p ** 4 + (3 * n - 1) * (3 - n) * (1 + p ** 2))
               / (16 * np.pi * (3 - n) * p ** 2)}
    elif kind == "naive":
        out = {"h_r_0": -(1 + n) / (4 * np.pi * p ** 2),
               "h_r_2": (1 + n) / (4 * np.pi * p ** 2),
               "h_n_0": np.full_like(p, (1 + n) * (3 * n - 1) / (8 * np.pi * (3 - n))),
               "h_n_2": -(3 * n - 1) / (16 * np.pi * p ** 2)}
    else:
        raise ValueError(f"kind must be 'exact' or 'naive', got {kind!r}")
    return {k: s * v for k, v in out.items()}


# --------------------------------------------------------------------------
# Symbolic derivation (sympy, imported lazily)
# --------------------------------------------------------------------------

def derive_symbolic():
    r"""Derive the verified closed forms with sympy (units R = 1, mu = 1).

    Scaling restores R and mu: the monopole depends on r/R only and scales as
    1/mu; the dipole and quadrupole pick up 1/R and 1/R^2.

    Steps

    1. Monopole ansatz :math:`u = A(r)\hat f + B(r)\hat r(\hat r\cdot\hat f)`
       with :math:`A = a_0 + a_1\ln r + a_2 r^2 + a_3 r^{-2}`,
       :math:`B = b_0 + b_2 r^2 + b_3 r^{-2}`; Navier's equation at exact
       rational points away from 0, :math:`u(R) = 0`, and net traction
       :math:`\oint\sigma\cdot\hat r\,ds = -\hat f` give a one-parameter family
       (free :math:`b_3`, the force-free :math:`r^{-2}` "dipole" singularity);
       the origin condition :math:`u = O(\ln r)` fixes :math:`a_3 = b_3 = 0`.
    2. Multipoles: the regular correction :math:`W` is a vector polynomial
       (degree 3 for the dipole, 4 for the quadrupole) solving Navier exactly
       with :math:`W = \mp(\hat n\cdot\nabla)^k K` on the unit circle
       (rational parametrisation of the circle, so every condition is a
       polynomial identity).

    Returns
    -------
    dict
        sympy objects: ``x, y, nu`` symbols; ``monopole`` (u for unit physical
        force along x), ``family`` (general solution without the origin
        condition, as a function of ``b3``), ``b3``; ``kelvin``; ``H0``;
        ``W1``, ``W2``; ``dipole_exact``, ``dipole_naive``,
        ``quadrupole_exact``, ``quadrupole_naive``; helpers ``navier``,
        ``stress``, ``net_force`` (callables on a 2-list of expressions).
    """
    import sympy as sp

    x, y, t, th = sp.symbols("x y t theta", real=True)
    nu = sp.symbols("nu")
    lam = 2 * nu / (1 - nu)
    r = sp.sqrt(x ** 2 + y ** 2)
    X = (x, y)

    def navier(u):
        div = sp.diff(u[0], x) + sp.diff(u[1], y)
        return [sp.diff(u[i], x, 2) + sp.diff(u[i], y, 2) + (lam + 1) * sp.diff(div, X[i])
                for i in range(2)]

    def stress(u):
        div = sp.diff(u[0], x) + sp.diff(u[1], y)
        return [[sp.diff(u[i], X[j]) + sp.diff(u[j], X[i]) + (lam * div if i == j else 0)
                 for j in range(2)] for i in range(2)]

    def net_force(u, radius=1):
        """Traction integral over the circle |x| = radius (sigma . r_hat ds)."""
        S = stress(u)
        pol = {x: radius * sp.cos(th), y: radius * sp.sin(th)}
        out = []
        for i in range(2):
            tr = (S[i][0] * x + S[i][1] * y).subs(pol)   # = radius * (sigma.r_hat)_i, ds = radius d theta / radius
            out.append(sp.simplify(sp.integrate(sp.expand(sp.simplify(tr)), (th, 0, 2 * sp.pi))))
        return out

    # exact rational points with rational radius (Pythagorean triples)
    pts = []
    for p, q in [(2, 1), (3, 1), (3, 2), (4, 1), (4, 3), (5, 2)]:
        for s in (sp.Rational(1, 2), sp.Rational(1, 3)):
            pts.append((sp.Rational(p * p - q * q, p * p + q * q) * s, sp.Rational(2 * p * q, p * p + q * q) * s))
    bpts = [(sp.Rational(3, 5), sp.Rational(4, 5)), (sp.Rational(5, 13), sp.Rational(12, 13)), (1, 0)]

    def at(e, pnt):
        return sp.numer(sp.together(sp.expand(e.subs({x: pnt[0], y: pnt[1]}))))

    a = sp.symbols("a0:4")
    b0, b2, b3 = sp.symbols("b0 b2 b3")
    A = a[0] + a[1] * sp.log(r) + a[2] * r ** 2 + a[3] / r ** 2
    B = b0 + b2 * r ** 2 + b3 / r ** 2
    u = [A * (1 if i == 0 else 0) + B * X[i] * x / r ** 2 for i in range(2)]
    eqs = [at(c, p) for p in pts for c in navier(u)] + [at(c, p) for p in bpts for c in u]
    eqs.append(net_force(u)[0] + 1)
    unk = [a[0], a[1], a[2], a[3], b0, b2]
    fam = list(sp.linsolve(eqs, unk))[0]
    family = [sp.simplify(ui.subs(dict(zip(unk, fam)))) for ui in u]
    monopole = [sp.simplify(ui.subs(b3, 0)) for ui in family]

    kelvin = [(-(3 - nu) * sp.log(r) * (1 if i == 0 else 0) + (1 + nu) * X[i] * x / r ** 2) / (8 * sp.pi)
              for i in range(2)]
    H0 = [sp.simplify(monopole[i] - kelvin[i]) for i in range(2)]
    circ = {x: (1 - t ** 2) / (1 + t ** 2), y: 2 * t / (1 + t ** 2)}

    def regular(bdata, deg):
        cs, w = [], []
        for i in range(2):
            terms = [x ** p * y ** q for p in range(deg + 1) for q in range(deg + 1 - p)]
            c = sp.symbols(f"w{i}_0:{len(terms)}")
            cs += c
            w.append(sum(ci * tm for ci, tm in zip(c, terms)))
        eq = []
        for comp in navier(w):
            eq += sp.Poly(sp.expand(comp), x, y).coeffs()
        for i in range(2):
            e = sp.together(sp.expand((w[i] - bdata[i]).subs(circ)))
            eq += sp.Poly(sp.numer(e), t).coeffs()
        sol = list(sp.linsolve(eq, cs))
        if not sol:
            raise RuntimeError("no regular polynomial correction of this degree")
        return [sp.factor(sp.expand(wi.subs(dict(zip(cs, sol[0]))))) for wi in w]

    dK = [sp.diff(k, x) for k in kelvin]
    d2K = [sp.diff(k, x, 2) for k in kelvin]
    W1 = regular([sp.simplify(v) for v in dK], 3)
    W2 = regular([sp.simplify(-v) for v in d2K], 4)
    return {
        "x": x, "y": y, "nu": nu, "b3": b3, "r": r,
        "monopole": monopole, "family": family, "kelvin": kelvin, "H0": H0,
        "W1": W1, "W2": W2,
        "dipole_exact": [-dK[i] + W1[i] for i in range(2)],
        "dipole_naive": [-sp.diff(monopole[i], x) for i in range(2)],
        "quadrupole_exact": [d2K[i] + W2[i] for i in range(2)],
        "quadrupole_naive": [sp.diff(monopole[i], x, 2) for i in range(2)],
        "navier": navier, "stress": stress, "net_force": net_force,
    }
