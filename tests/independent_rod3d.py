"""An independent reference for 3D nonlinear checks: the extensible Kirchhoff rod by shooting.

Nothing here imports femnet.  A rod clamped at ``s = 0`` along the unit vector ``t0``
carries a tip force ``F`` (dead) and a tip moment.  Along the reference arc length:
``r' = (1 + N / EA) R t0`` (``N = n . R t0``), ``R' = R [kappa]_x`` (``kappa`` the
curvature in the reference frame), the internal force ``n = F`` (no distributed load),
``m' = -r' x n`` and ``m = R C kappa`` with ``C = EI (I - t0 t0^T) + GJ t0 t0^T`` (an
isotropic section).  The tip condition on the moment is ``m(L) = T(psi)^-T M``: a
moment ``M`` conjugate to the tip's rotation vector ``psi`` (``R(L) = exp(psi)``,
``T(psi) = I + (1 - cos th)/th^2 [psi]_x + (th - sin th)/th^3 [psi]_x^2``, the spin of
``exp(psi)`` per ``dpsi``), the moment load of a rotation-vector dof.  Shooting on
``m(0)``.
"""

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve
from scipy.spatial.transform import Rotation


def _hat(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _T(psi):
    th = np.linalg.norm(psi)
    S = _hat(psi)
    if th < 1e-8:
        return np.eye(3) + 0.5 * S + S @ S / 6.0
    return np.eye(3) + (1 - np.cos(th)) / th ** 2 * S + (th - np.sin(th)) / th ** 3 * S @ S


def rod_tip(t0, F, M, L=1.0, EA=1e6, EI=1.0, GJ=2 / 3, steps=8):
    """``(tip displacement (3,), tip rotation vector (3,), m(0) (3,))`` of the clamped rod
    (the loads applied in ``steps`` increments, each shot from the last)."""
    m0 = np.zeros(3)
    for lam in np.arange(1, steps + 1) / steps:
        u, psi, m0 = _rod_tip(t0, lam * np.asarray(F, float), lam * np.asarray(M, float), L, EA, EI, GJ, m0)
    return u, psi, m0


def _rod_tip(t0, F, M, L, EA, EI, GJ, guess):
    t0 = np.asarray(t0, float) / np.linalg.norm(t0)
    C = EI * (np.eye(3) - np.outer(t0, t0)) + GJ * np.outer(t0, t0)
    Cinv = np.linalg.inv(C)

    def rhs(s, y):
        R = y[3:12].reshape(3, 3)
        m = y[12:]
        d3 = R @ t0
        rp = (1.0 + F @ d3 / EA) * d3
        k = Cinv @ (R.T @ m)
        return np.concatenate([rp, (R @ _hat(k)).ravel(), -np.cross(rp, F)])

    def end(m0):
        y0 = np.concatenate([np.zeros(3), np.eye(3).ravel(), m0])
        return solve_ivp(rhs, (0.0, L), y0, rtol=1e-12, atol=1e-13, method="DOP853").y[:, -1]

    def tip_condition(m0):
        y = end(m0)
        R = y[3:12].reshape(3, 3)
        psi = Rotation.from_matrix(R).as_rotvec()
        return y[12:] - np.linalg.solve(_T(psi).T, M)
    m0 = fsolve(tip_condition, guess, xtol=1e-12)
    if np.abs(tip_condition(m0)).max() > 1e-9 * max(1.0, np.abs(m0).max()):
        raise RuntimeError("shooting did not converge")
    y = end(m0)
    R = y[3:12].reshape(3, 3)
    return y[:3] - L * t0, Rotation.from_matrix(R).as_rotvec(), m0
