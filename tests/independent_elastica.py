"""Independent references for the nonlinear benchmarks: the extensible elastica by shooting.

Nothing here imports femnet.  A planar rod is Reissner's extensible, shear-rigid
elastica: along the reference arc length ``s``, ``x' = (1 + e) cos(theta)``, ``y' = (1 +
e) sin(theta)``, ``theta' = M / EI``, ``M' = -(x' F_y - y' F_x)``, ``e = (F_x cos(theta) +
F_y sin(theta)) / EA``, with ``F`` the force the rod beyond ``s`` exerts on the rod
before it (``-R`` minus the loads passed, ``R`` the reaction at ``s = 0``).
"""

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve, minimize_scalar

#: Lee's frame (Lee, Manuel & Rossow 1968): two members of length 120, E = 720, A = 6,
#: I = 2, rigidly joined, pinned at both supports, the load 24 from the joint
LEE = dict(EA=4320.0, EI=1440.0, L=120.0, a=24.0)
#: its limit load by :func:`lee_limit` (the test ``test_lee_reference_by_shooting`` recomputes it)
LEE_LIMIT = 1.85567275


def _rhs(s, y, Fx, Fy, EA, EI):
    x, yy, th, M = y
    e = 1.0 + (Fx * np.cos(th) + Fy * np.sin(th)) / EA
    return [e * np.cos(th), e * np.sin(th), M / EI, -(e * np.cos(th) * Fy - e * np.sin(th) * Fx)]


def _lee_shoot(th0, Rx, Ry, P, EA, EI, L, a):
    """Base (0, 0) to the joint (0, L), the beam to the load point (a, L) and on to (L, L):
    the end values at the load point and at the far support."""
    o = dict(rtol=1e-12, atol=1e-10)
    F = (-Rx, -Ry, EA, EI)
    y = solve_ivp(_rhs, (0, L), [0.0, 0.0, np.pi / 2 + th0, 0.0], args=F, **o).y[:, -1].copy()
    y[2] -= np.pi / 2                                   # the rigid joint turns the tangent by 90 degrees
    y1 = solve_ivp(_rhs, (0, a), y, args=F, **o).y[:, -1]
    y2 = solve_ivp(_rhs, (0, L - a), y1, args=(-Rx, -Ry + P, EA, EI), **o).y[:, -1]
    return y1, y2


def lee_load(v, guess, EA=LEE["EA"], EI=LEE["EI"], L=LEE["L"], a=LEE["a"]):
    """``(th0, Rx, Ry, P)`` with the load point ``v`` below its reference height
    (displacement control: the far support pinned, no moment at either support)."""
    def res(u):
        y1, y2 = _lee_shoot(*u, EA, EI, L, a)
        return [y2[0] - L, y2[1] - L, y2[3], y1[1] - (L - v)]
    return fsolve(res, guess, xtol=1e-13)


def lee_limit():
    """Lee's frame's limit load: the largest load along displacement control."""
    g = np.zeros(4)
    vs = np.linspace(2.0, 56.0, 28)
    loads = []
    for v in vs:
        g = lee_load(v, g)
        loads.append(g.copy())
    i = int(np.argmax([u[3] for u in loads]))
    r = minimize_scalar(lambda v: -lee_load(v, loads[i])[3], bracket=(vs[i - 1], vs[i], vs[i + 1]), tol=1e-10)
    return -r.fun
