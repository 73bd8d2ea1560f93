r"""Memory guard: estimate a problem's size before building it, refuse what cannot fit.

A Mikado network of stick density ``q = N L^2/A`` (:mod:`femnet.network.density`)
has ``q^2/(pi L^2)`` crossings per unit area; after pruning nearly all of them
carry load, and each free crosslink carries two translations and one rotation
per filament through it, so the frame has about

.. math::

    n_\mathrm{dof} \approx c_A \frac{q^2 A}{\pi L^2} + c_P \frac{q P}{L}

degrees of freedom for a region of area ``A`` and wall perimeter ``P`` (the
wall points carry a rotation each).  ``c_A = 4.1``, ``c_P = 1.9`` are fitted
to measured networks (``make_dofs`` on seed 0, lambda/L = 0.191): they
overestimate the measured count by 0-30 % for L/l_c = 8-60 and R = L-10 L
and by 3 % at R = 10 L, L/l_c = 29.1 (779 258 measured dofs).

The peak memory of a direct (Cholesky) solve grows like the fill of a
nested-dissection factor of a 2D mesh, ``n log2 n``:
``bytes ~ 95 MB + 125 n log2 n``, fitted to the peak RSS of ``femnet bench
scaling`` with the AMD ordering (``docs/performance.md``, its baseline table:
R = L .. 10 L, 6.6k .. 779k dofs, 0.1 .. 1.8 GB; the fit overestimates each
point by 1-9 %).  It covers ``--ordering amd``; the default nested-dissection
ordering peaks at about half of it (R = 10 L: 865 MB of 2001 estimated).  AMG-CG needs no
fill: ``95 MB + 1.5 kB n`` (an R = 4 L network, 130k dofs, held 274 MB of
RSS while being solved with ``--solver amg``).

The memory model itself (:func:`~femnet.solvers.memory.solver_bytes`, its
constants, 3D included, and :func:`~femnet.solvers.memory.available_bytes`)
lives in :mod:`femnet.solvers.memory`, where the automatic solver choice
(:mod:`femnet.solvers.auto`) reads it too.

:func:`check_memory` compares an estimate with ``MemAvailable`` of
``/proc/meminfo``: above it the run is refused with a :class:`FemnetError`
naming the estimate and the ways out, above half of it a warning goes to
stderr.  Commands call it before generating anything.
"""

import math
import sys

import numpy as np

from femnet.errors import FemnetError, arg
from femnet.solvers.memory import available_bytes, solver_bytes

#: fitted dof constants (see the module docstring)
C_AREA, C_PERIMETER = 4.1, 1.9


def estimate_dofs(L_over_lc, area, perimeter=0.0, L=1.0, midpoints=False):
    """Estimated frame dofs of a network region (see the module docstring).

    Parameters
    ----------
    L_over_lc : float
        density, filament length over mean crosslink spacing (> 3).
    area : float
        area of the region (``pi R^2`` for the disc, ``Lx Ly`` for a box).
    perimeter : float
        length of the pinned wall (``2 pi R``; 0 for a periodic box).
    L : float
        filament length.
    midpoints : bool
        explicit midpoint nodes (3 more dofs per segment, about 2 segments
        per node).

    Returns
    -------
    float
        estimated number of degrees of freedom (``inf`` when it overflows).
    """
    from femnet.network.density import q_from_L_over_lc
    q = q_from_L_over_lc(L_over_lc)
    n = float(C_AREA * q * q * (area / (math.pi * L * L)) + C_PERIMETER * q * perimeter / L)
    if midpoints:
        n *= 1.0 + 6.0 / 4.0
    return n if math.isfinite(n) else math.inf


def disc_dofs(L_over_lc, R, L=1.0, midpoints=False):
    """:func:`estimate_dofs` of the paper's disc of radius ``R``."""
    return estimate_dofs(L_over_lc, math.pi * R * R, 2 * math.pi * R, L, midpoints)


def box_dofs(L_over_lc, box, L=1.0, capture=None):
    """Estimated dofs of a periodic box: 2D ``(Lx, Ly)`` (:func:`estimate_dofs`,
    no wall) or 3D ``(Lx, Ly, Lz)`` of random rods with capture distance
    ``capture`` (``N`` rods with ``nu`` crosslinks each, two rods per
    crosslink: 3 translations per crosslink and 3 rotations per rod
    incidence, 9 per crosslink)."""
    if len(box) == 2:
        return estimate_dofs(L_over_lc, float(box[0]) * float(box[1]), 0.0, L)
    from femnet.network.rods3d import nu_from_L_over_lc_capture, rod_number
    n, D = rod_number(L_over_lc, box, L, capture)
    return 9.0 * 0.5 * n * nu_from_L_over_lc_capture(L_over_lc, D / L)


#: memory of generating a 3D network (``femnet network --dim 3``): a base, bytes per
#: segment and, for random rods, per piece of the neighbour search
#: (:func:`femnet.network.rods3d.find_contacts`); fitted to the peak RSS of six rod networks
#: (L/l_c 6-20, boxes 2.2-4, capture 0.002-0.05 l_c: 0.13-0.97 GB, the fit 0.83-1.37 of
#: each) and four lattices (SC 40, 64, FCC 20, 32: 0.13-0.27 GB, 225 B a bond; docs/3d.md)
GEN_BASE_BYTES, GEN_SEGMENT_BYTES, GEN_PIECE_BYTES = 139e6, 225.0, 194.0


def rods_generation_bytes(L_over_lc, box, L=1.0, capture=None):
    """Estimated peak memory of :func:`~femnet.network.rods3d.make_rod_network`
    (``inf`` when the rod number overflows): ``N (nu - 1)`` segments and ``N P``
    search pieces from the closed-form rod number ``N`` and crosslinks per rod ``nu``."""
    from femnet.network.rods3d import MAX_PIECES, nu_from_L_over_lc_capture, rod_number
    n, D = rod_number(L_over_lc, box, L, capture)
    pieces = float(np.clip(np.ceil(L / (2 * D)), 1, MAX_PIECES))
    nu = nu_from_L_over_lc_capture(L_over_lc, D / L)
    need = GEN_BASE_BYTES + float(n) * (GEN_SEGMENT_BYTES * max(nu - 1.0, 1.0) + GEN_PIECE_BYTES * pieces)
    return need if math.isfinite(need) else math.inf


def lattice_generation_bytes(kind, cells):
    """Estimated peak memory of a :mod:`~femnet.network.lattice3d` lattice of
    ``cells^3`` cubic cells (``sc``: 3 bonds a cell, ``fcc``: 24)."""
    return GEN_BASE_BYTES + GEN_SEGMENT_BYTES * {"sc": 3, "fcc": 24}[kind] * float(cells) ** 3


def check_bytes(need, what, ways, available=None, warn=None, estimate=None):
    """Refuse (:class:`FemnetError`) a run of ``need`` estimated bytes above the
    available memory (default ``MemAvailable``; no check where unknown),
    naming the estimate (``estimate``, default ``about <need>``) and ``ways``
    out (a sequence, or a function of nothing giving one); warn above half
    of it.  Returns ``need``."""
    avail = available_bytes() if available is None else float(available)
    if avail is None:
        return need
    est = f"about {_gb(need)}" if estimate is None else estimate
    if not need <= avail:
        ways = ways() if callable(ways) else ways
        raise FemnetError(f"{what} needs {est}, more than the {_gb(avail)} available; "
                          f"use {', '.join(ways)}")
    if need > 0.5 * avail:
        (warn or (lambda m: print(m, file=sys.stderr)))(
            f"femnet: warning: {what} needs {est}, more than half of the {_gb(avail)} available")
    return need


#: most load or strain increments of one nonlinear path (each factors the tangent at least once)
MAX_STEPS = 10 ** 6


def check_steps(steps, row_bytes):
    """Refuse a nonlinear path of more than :data:`MAX_STEPS` increments.

    ``row_bytes`` is what one increment keeps (its row of the load path or
    strain table); the refusal names that estimate.  Returns ``steps *
    row_bytes``, to pass to :func:`check_memory` as ``extra_bytes``.
    """
    need = float(steps) * float(row_bytes)
    if steps > MAX_STEPS:
        raise FemnetError(f"argument {arg('steps')}: expected at most {MAX_STEPS} increments (each "
                          f"factors the tangent at least once and keeps a row of the path: "
                          f"{steps} would keep about {_gb(need)}), got {steps}")
    return need


def _gb(b):
    return f"{b / 1e9:.3g} GB"


def _default_ways(n_dof, solver, copies, extra_bytes, dim=2):
    solver_name = solver[0] if isinstance(solver, tuple) else str(solver).partition(":")[0]
    ways = []
    if copies > 1:
        ways.append(f"fewer {arg('workers')}")
    if solver_name != "amg" and dim == 2:          # 3D rods: AMG-CG does not converge (docs/3d.md)
        amg = copies * solver_bytes(n_dof, "amg", dim) + float(extra_bytes)
        ways.append(f"{arg('solver')} amg (about {_gb(amg)})")
    return ways + ["a smaller problem", f"a cluster via {arg('scheduler')}"]


def check_memory(n_dof_estimate, solver="cholmod", copies=1, what="this run",
                 extra_bytes=0.0, ways=None, available=None, warn=None, dim=2, fill=1.0):
    """Refuse a run whose estimated memory exceeds the available memory.

    Parameters
    ----------
    n_dof_estimate : float
        estimated degrees of freedom of one network (e.g. :func:`disc_dofs`).
    solver : str or tuple
        linear solver (``cholmod`` etc. or ``amg``).
    copies : int
        networks held in memory at once (worker processes).
    what : str
        names the run in the messages.
    extra_bytes : float
        memory held besides the networks (e.g. an ensemble's accumulators).
    ways : sequence of str, optional
        the ways out named in the refusal (default: fewer ``workers`` where
        ``copies > 1``, ``solver`` amg for a direct solver, a smaller
        problem, a cluster via ``scheduler``).
    available : float, optional
        available bytes (default: :func:`available_bytes`; no check if unknown).
    warn : callable, optional
        ``warn(str)`` for the above-half warning (default: print to stderr).
    dim : int
        2 or 3 (:func:`solver_bytes`).
    fill : float
        3D: the relative fill of the factor (:func:`~femnet.solvers.memory.rods_fill`).

    Returns
    -------
    float
        the estimated peak memory in bytes.

    Raises
    ------
    FemnetError
        if the estimate exceeds the available memory; the message names the
        estimate and the ways out (the amg solver, a cluster via a
        scheduler, a smaller problem).
    """
    one = solver_bytes(n_dof_estimate, solver, dim, fill)
    need = copies * one + float(extra_bytes)
    if copies > 1:
        est = f"about {n_dof_estimate:.3g} dofs per network, {_gb(need)} ({copies} x {_gb(one)})"
    else:
        est = f"about {n_dof_estimate:.3g} dofs, {_gb(need)}"
    default = lambda: _default_ways(n_dof_estimate, solver, copies, extra_bytes, dim)  # noqa: E731
    return check_bytes(need, what, default if ways is None else ways, available, warn, est)
