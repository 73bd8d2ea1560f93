"""One entry to an equilibrium path: load control or arc-length continuation.

:func:`solve_path` checks the load factors and follows the path by load
control (:func:`femnet.nonlinear.newton.newton_path`) or, with
``NewtonOptions(arc_length=True)``, by arc length
(:func:`femnet.nonlinear.arclength.arc_length_path`); both share the Newton
corrector and the path bookkeeping of :mod:`femnet.nonlinear.newton`.
"""

import numpy as np

from femnet.errors import FemnetError
from femnet.nonlinear.arclength import arc_length_path
from femnet.nonlinear.newton import NewtonOptions, newton_path
from femnet.nonlinear.tracking import Tracker


def solve_path(frame, loads, options=None, x0=None, callback=None, adapt=None, resolve=None):
    """Follow the equilibrium path through the load factors ``loads`` (increasing).

    ``callback(k, x, lam, state, tangent)`` is called at each target (e.g. to
    measure a tangent modulus).  ``adapt(k, x, lam, state, x_start, lam_start, tangent)``,
    if given, is asked after each target converged whether the model must
    change (:class:`~femnet.nonlinear.refine.Refiner` refines segments;
    ``tangent`` the Newton factorizations of the target): it returns None, or ``(frame,
    x, lam, x_before)``, a new frame and a state in its dofs to go on from:
    either the converged state carried over (``lam`` the target: Newton
    re-converges it on the new frame at that load; ``x_before``, the
    target's start in the new dofs, keeps the secant predictor) or the
    target's start (``lam = lam_start``: the target is solved again); the
    iterations of every attempt are counted.
    ``resolve``: the refinement hook of the stability tracking
    (:class:`~femnet.nonlinear.tracking.Tracker`, ``on_indefinite="track"``).
    Returns :class:`~femnet.nonlinear.newton.PathResult` (its
    ``frame`` the last one); raises :class:`~femnet.errors.FloppyNetworkError`
    at a singular tangent (see the module text) and
    :class:`~femnet.errors.FemnetError` if a step cannot be converged with
    ``max_cuts`` halvings.
    """
    opts = options or NewtonOptions()
    loads = np.asarray(loads, dtype=float)
    if loads.ndim != 1 or not len(loads) or not np.all(np.isfinite(loads)) \
            or np.any(np.diff(np.concatenate([[0.0], loads])) <= 0):
        raise FemnetError("load factors must be finite and increase from 0")
    tracker = None
    if opts.on_indefinite == "track":
        tracker = Tracker(opts.branch, resolve)
    if opts.arc_length:
        if adapt is not None:
            raise FemnetError("arc-length continuation keeps its model: no adaptive segments")
        return arc_length_path(frame, loads[-1], loads[0], opts, x0, callback, tracker)
    return newton_path(frame, loads, opts, x0, callback, adapt, tracker)
