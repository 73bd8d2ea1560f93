r"""How a network transmits an active load to its boundary: dipoles, amplification, decay.

For a solved problem (:class:`~femnet.frame.solution.Solution` of a
:class:`~femnet.problem.model.Problem` with active loads,
:mod:`femnet.problem.active`) and the load's centre ``c``.  Symbols
(``d`` the dimension; positions ``y_i = x_i - c``, in a periodic box the
minimum image about ``c``, so a load smaller than half the box is one
piece; ``(outer)`` the outer product ``(a (outer) b)_kl = a_k b_l``):

``P`` (d, d), the local dipole
    ``P = sum_i y_i (outer) f_i`` over the applied forces ``f_i``: pairs,
    cells, inclusions' pulls, any nodal force, and the reactions at the
    nodes whose displacement an inclusion imposes (the forces it exerts).
    A contractile pair ``F > 0`` between nodes ``d_ij`` apart has
    ``P = -F d_ij (outer) d_ij / |d_ij|``, ``tr P = -F |d_ij|``.
``D`` (d, d), the boundary dipole
    disc (supported wall): ``D = -sum_w y_w (outer) R_w`` over the wall
    reactions ``R_w`` (the problem's own supports, not an inclusion's);
    periodic box at fixed shape: ``D = P - sum_s c_s (outer) g_s``, the
    members' virial ``sum_s c_s (outer) g_s = V <sigma>`` removed from
    ``P``: ``D = -V Sigma`` with ``Sigma = <sigma> - P / V`` the
    box-averaged stress that counts the active forces as internal members
    (tension positive: the stress the box exerts to keep its shape).  By
    the virial identity (:func:`virial`) the periodic formula also gives
    the disc's ``D``.  A homogeneous continuum has ``D = P``.
``A = tr D / tr P``
    the isotropic transmission (amplification when above 1).  By Betti
    reciprocity ``D : e = sum_i f_i . u^(e)(x_i)`` (:func:`reciprocal_work`),
    ``u^(e)`` the response to the affine boundary displacement ``e x``
    (disc wall) or to the box strain ``e``; for a pair, ``A`` is the
    pair's axial strain under the unit isotropic strain ``e = 1``
    (:func:`pair_strains`).
``T_dev = |dev D| / |dev P|``
    the deviatoric transmission; ``dev X = sym X - (tr X / d) 1``,
    ``|X| = (X : X)^(1/2)``.
``angle``
    degrees in [0, 90] between the principal axes of ``dev P`` and
    ``dev D`` (the eigenvectors of their largest eigenvalues).
``alpha``, ``(r_min, r_max)``
    far-field decay exponent: ``<|u|>`` over the free nodes in
    :data:`DECAY_BINS` geometric shells about ``c`` between ``r_min`` and
    ``r_max``, ``-alpha`` the least-squares slope of ``log <|u|>`` against
    ``log r`` over the shells that hold a node (NaN with fewer than three).
``s_frac``
    the stretching fraction, stretching energy over total energy.
``euler``
    the factor by which the load would have to grow for the most
    compressed segment to reach its Euler load ``pi^2 kappa / l^2`` (inf
    when none is compressed): the linear estimate of the first buckling.

The virial identity (:func:`virial`), exact for every solved frame (the
equilibrium of every node and every segment, nothing else): with ``F_i``
all external forces on node ``i`` (applied plus reactions), ``c_s`` the
chord of segment ``s`` (from node a to node b, periodic image included) and
``g_s`` the force node b exerts on the segment's b end,
``sum_i x_i (outer) F_i + sum_s (n_s W) (outer) g_s = sum_s c_s (outer) g_s``
(``n_s W`` the image shift of a periodic segment, 0 in a disc), and its
antisymmetric part is the moment balance: in 2D ``sum_i x_i x F_i +
sum_i (M_i + M^R_i) = 0`` (applied and reaction moments) with
``c_s x g_s = -(M_a + M_b)`` per segment (3D: the same with vectors).

A geometrically nonlinear solution (:mod:`femnet.nonlinear.problem`, its load
description ``nonlinear``) is measured in its current configuration: positions
``x_i + u_i``, the current chords ``c_s`` (``c_s - (x_b - x_a)`` the image shift
strained with the box), the applied forces where they act there, and ``g_s``
from the segments' end forces in global axes (``end_forces`` (m, 6) of the
solve: the functions that need ``g_s`` take it).  The virial identity holds
there exactly as above.
"""

import numpy as np

from femnet.problem.active import fibre_chords, image, inclusion_supports

#: geometric shells of the decay fit
DECAY_BINS = 8


def _outer(y, f):
    return np.einsum("ik,il->kl", y, f)


def nonlinear(sol):
    """Whether ``sol`` is a geometrically nonlinear solution (measured in its current
    configuration)."""
    return bool(sol.load.description.get("nonlinear", False))


def positions(sol):
    """(n, dim) node positions: the reference ones, the current ones of a nonlinear
    solution."""
    geo = sol.geometry
    return geo.points + sol.displacement if nonlinear(sol) else geo.points


def chords(sol):
    """(m, dim) segment chords ``c_s`` (a to b, periodic images included): reference,
    or current for a nonlinear solution (the image shift strained by the load
    factor times the problem's strain)."""
    geo = sol.geometry
    c = geo.segment_vectors()
    if not nonlinear(sol):
        return c
    a, b = geo.segments.T
    c = c + sol.displacement[b] - sol.displacement[a]
    if geo.box is not None and geo.strain is not None:
        lam = float(sol.load.description.get("load_factor", 1.0))
        c = c + lam * (geo.shift * geo.box) @ np.asarray(geo.strain, float).T
    return c


def segment_end_forces(sol, end_forces=None):
    """(m, dim) ``g_s``: the force node b exerts on each segment's b end (``end_forces``
    (m, 6), global axes: a nonlinear solve's, needed for its solutions)."""
    if end_forces is not None:
        return np.asarray(end_forces)[:, 3:5]
    if nonlinear(sol):
        raise ValueError("a nonlinear solution's segment end forces are its solve's end_forces")
    if sol.end_force is not None:                       # 3D
        return sol.end_force[:, 1]
    geo = sol.geometry
    c = geo.segment_vectors()
    t = c / np.linalg.norm(c, axis=1)[:, None]
    n = np.column_stack([-t[:, 1], t[:, 0]])
    return sol.axial_force[:, None] * t + sol.shear_force[:, None] * n


def member_virial(sol, end_forces=None):
    """(dim, dim) ``sum_s c_s (outer) g_s`` over the segments (``V <sigma>``)."""
    return _outer(chords(sol), segment_end_forces(sol, end_forces))


def virial(sol, end_forces=None):
    """``(lhs, rhs)`` (dim, dim) of the virial identity (module docstring):
    ``lhs = sum_i x_i (outer) F_i + sum_s (c_s - (x_b - x_a)) (outer) g_s`` (the
    second term the image shifts ``n_s W``, 0 in a disc), ``rhs = sum_s c_s (outer)
    g_s``; in the current configuration for a nonlinear solution (``end_forces``
    its solve's)."""
    geo = sol.geometry
    F = sol.applied_force + sol.reaction
    x = positions(sol)
    lhs = _outer(x, F)
    g = segment_end_forces(sol, end_forces)
    if geo.box is not None:
        a, b = geo.segments.T
        lhs = lhs + _outer(chords(sol) - (x[b] - x[a]), g)
    return lhs, member_virial(sol, end_forces)


def moment_balance(sol):
    """``(torque of the external forces, external moments, sum_s (M_a + M_b))``
    (2D, a problem without periodic images): the first two sum to zero, the
    last equals the second."""
    geo = sol.geometry
    x, F = geo.points, sol.applied_force + sol.reaction
    torque = float(np.sum(x[:, 0] * F[:, 1] - x[:, 1] * F[:, 0]))
    applied = float(np.sum(sol.load.moment)) if sol.load.moment is not None else 0.0
    return torque, applied + float(np.sum(sol.reaction_moment)), float(np.sum(sol.moment))


def active_nodes(sol):
    """``(nodes, forces)``: where the active load acts and with what: the applied
    forces and the reactions at the nodes an inclusion displaces."""
    f = np.array(sol.applied_force, float)
    nodes, _ = inclusion_supports(sol.geometry)
    f[nodes] += sol.reaction[nodes]
    return np.nonzero(np.any(f != 0, axis=1))[0], f


def local_dipole(sol, centre):
    """``P`` (dim, dim) about ``centre`` (module docstring)."""
    geo = sol.geometry
    nodes, f = active_nodes(sol)
    return _outer(image(geo, positions(sol)[nodes] - centre), f[nodes])


def wall_nodes(sol):
    """(n,) bool: the nodes the problem supports itself (its wall), not an inclusion."""
    geo = sol.geometry
    wall = np.asarray(geo.fix, bool)[:, :geo.dim].any(axis=1)
    nodes, _ = inclusion_supports(geo)
    wall[nodes] = False
    return wall


def boundary_dipole(sol, centre, end_forces=None):
    """``D`` (dim, dim) about ``centre``: from the wall reactions in a supported
    problem, ``P - sum_s c_s (outer) g_s`` in a periodic box without a wall
    (``end_forces``: a nonlinear solve's)."""
    geo = sol.geometry
    wall = wall_nodes(sol)
    if wall.any():
        return -_outer(image(geo, positions(sol)[wall] - centre), sol.reaction[wall])
    return local_dipole(sol, centre) - member_virial(sol, end_forces)


def reciprocal_work(sol, strained, centre):
    """``sum_i f_i . u^(e)(x_i)``: the work of ``sol``'s active forces on the
    displacements of ``strained``, the solution of the same problem under a
    boundary strain ``e`` (a disc's wall moved by ``e x``, or a box strain
    ``e``: the displacement of the image ``y_i + c`` of node ``i`` is
    ``u_i + e (y_i + c - x_i)``)."""
    geo = sol.geometry
    nodes, f = active_nodes(sol)
    u = strained.displacement[nodes]
    e = strained.geometry.strain
    if e is not None and geo.box is not None:
        x = geo.points[nodes]
        u = u + (image(geo, x - centre) + centre - x) @ np.asarray(e, float).T
    return float(np.sum(f[nodes] * u))


def pair_strains(strained, nodes):
    """(k,) axial strains ``(u_j - u_i) . d / |d|^2`` of the node pairs ``nodes``
    (k, 2) in the solution ``strained`` (``d`` the reference line, minimum image)."""
    geo = strained.geometry
    i, j = np.asarray(nodes).T
    return _strain_along(strained, i, j, image(geo, geo.points[j] - geo.points[i]))


def _strain_along(strained, i, j, d):
    """(k,) ``(u(x_i + d) - u_i) . d / |d|^2``: node ``j`` reached at ``x_i + d``
    (in a strained box an image of ``j``, displaced by ``u_j + e (x_i + d - x_j)``)."""
    geo = strained.geometry
    du = strained.displacement[j] - strained.displacement[i]
    e = geo.strain
    if e is not None and geo.box is not None:
        du = du + (d - (geo.points[j] - geo.points[i])) @ np.asarray(e, float).T
    return np.sum(du * d, axis=1) / np.sum(d * d, axis=1)


def chord_strains(strained, max_span, centre, region=None):
    """``(length (c,), strain (c,))`` of every chord of ``k = 1 .. max_span``
    consecutive segments of one fibre (:func:`~femnet.problem.active.fibre_chords`)
    with free ends and its midpoint within ``region`` of ``centre`` (None:
    anywhere): its length and its axial strain in ``strained``.  Under the unit
    isotropic strain this is, by Betti, the ``A`` of a force pair on the chord's
    ends (a bond pair for ``k = 1``): every pair's transmission from one solve."""
    geo = strained.geometry
    free = ~np.asarray(geo.fix, bool)[:, :geo.dim].any(axis=1)
    lengths, strains = [], []
    for k in range(1, int(max_span) + 1):
        a, b, chord = fibre_chords(geo, k)
        mid = image(geo, geo.points[a] + 0.5 * chord - centre)
        ok = free[a] & free[b]
        if region is not None:
            ok &= (mid ** 2).sum(axis=1) < region ** 2
        lengths.append(np.linalg.norm(chord[ok], axis=1))
        strains.append(_strain_along(strained, a[ok], b[ok], chord[ok]))
    return np.concatenate(lengths), np.concatenate(strains)


def deviator(X):
    """``sym X - (tr X / d) 1``."""
    S = 0.5 * (X + X.T)
    return S - np.trace(S) / len(S) * np.eye(len(S))


def principal_axis(X):
    """Unit eigenvector of the largest eigenvalue of ``dev X``."""
    w, v = np.linalg.eigh(deviator(X))
    return v[:, -1]


def axis_angle(P, D):
    """Degrees in [0, 90] between the principal axes of ``dev P`` and ``dev D``."""
    c = abs(float(principal_axis(P) @ principal_axis(D)))
    return float(np.degrees(np.arccos(min(c, 1.0))))


def decay_exponent(sol, centre, r_min, r_max, bins=DECAY_BINS):
    """``alpha``: ``<|u|> ~ r^-alpha`` over ``bins`` geometric shells about ``centre``
    between ``r_min`` and ``r_max`` (free nodes only); NaN with fewer than three
    occupied shells."""
    geo = sol.geometry
    free = ~np.asarray(geo.fix, bool)[:, :geo.dim].any(axis=1)
    r = np.linalg.norm(image(geo, geo.points[free] - centre), axis=1)
    u = np.linalg.norm(sol.displacement[free], axis=1)
    edges = np.geomspace(r_min, r_max, bins + 1)
    k = np.searchsorted(edges, r, side="right") - 1
    inside = (k >= 0) & (k < bins)
    cnt = np.bincount(k[inside], minlength=bins)
    ok = cnt > 0
    if ok.sum() < 3:
        return float("nan")
    mean_u = np.bincount(k[inside], u[inside], minlength=bins)[ok] / cnt[ok]
    mean_r = np.bincount(k[inside], r[inside], minlength=bins)[ok] / cnt[ok]
    if np.any(mean_u <= 0):
        return float("nan")
    slope = np.polyfit(np.log(mean_r), np.log(mean_u), 1)[0]
    return float(-slope)


def euler_factor(sol):
    """The load factor at which the most compressed segment reaches ``pi^2 kappa / l^2``
    (inf when none is compressed)."""
    geo = sol.geometry
    N = np.asarray(sol.axial_force, float)
    comp = N < 0
    if not comp.any():
        return float("inf")
    l = geo.segment_lengths()[comp]
    return float(np.min(np.pi ** 2 * geo.kappa[comp] / l ** 2 / -N[comp]))


#: the measures of :func:`active_measures`, in order (``P``, ``D`` as xx, yy, xy:
#: their symmetric parts)
MEASURES = ("P_xx", "P_yy", "P_xy", "D_xx", "D_yy", "D_xy", "A", "dev_ratio", "angle_deg",
            "decay_exponent", "sfrac", "energy", "euler_factor")


def active_measures(sol, centre, window, end_forces=None):
    """The measures of one solved active load (2D), as a dict of :data:`MEASURES`
    plus ``P``, ``D`` (2, 2); ``window`` ``(r_min, r_max)`` of the decay fit;
    ``end_forces`` (m, 6) a nonlinear solve's (current configuration)."""
    centre = np.asarray(centre, float)
    P, D = local_dipole(sol, centre), boundary_dipole(sol, centre, end_forces)
    Ps, Ds = 0.5 * (P + P.T), 0.5 * (D + D.T)
    dp = np.linalg.norm(deviator(P))
    out = dict(P_xx=Ps[0, 0], P_yy=Ps[1, 1], P_xy=Ps[0, 1], D_xx=Ds[0, 0], D_yy=Ds[1, 1],
               D_xy=Ds[0, 1], A=np.trace(D) / np.trace(P) if np.trace(P) != 0 else np.nan,
               dev_ratio=np.linalg.norm(deviator(D)) / dp if dp > 0 else np.nan,
               angle_deg=axis_angle(P, D), decay_exponent=decay_exponent(sol, centre, *window),
               sfrac=float(sol.stretch_energy.sum()) / sol.energy if sol.energy > 0 else np.nan,
               energy=sol.energy,
               euler_factor=euler_factor(sol))
    out = {k: float(v) for k, v in out.items()}
    out.update(P=P, D=D)
    return out
