"""Geometrically nonlinear (corotational) frames: elements, Newton path solver, simple shear.

:mod:`~femnet.nonlinear.corotational` holds the element arrays (:class:`Frame`)
and the corotational beam-column element, :mod:`~femnet.nonlinear.segments`
splits segments into several elements, :mod:`~femnet.nonlinear.estimate` the
a posteriori error of a subdivision (every segment once refined) and
:mod:`~femnet.nonlinear.refine` the ``auto`` refinement along a path that uses
it, :mod:`~femnet.nonlinear.newton` the Newton-Raphson corrector and load
stepping, :mod:`~femnet.nonlinear.arclength` arc-length continuation through
limit points (``NewtonOptions(arc_length=True)``),
:mod:`~femnet.nonlinear.stability` and :mod:`~femnet.nonlinear.tracking` the
inertia of the tangent and the critical points along a path (located,
classified, the stable branch followed), :mod:`~femnet.nonlinear.path` the one
entry to a path (:func:`solve_path`), :mod:`~femnet.nonlinear.solve` the final
state with the keys of a linear solve, :mod:`~femnet.nonlinear.shear` large
simple shear of periodic networks.  See docs/nonlinear.md.
"""

from femnet.nonlinear.corotational import Frame
from femnet.nonlinear.newton import NewtonOptions, PathResult
from femnet.nonlinear.path import solve_path
from femnet.nonlinear.solve import solve_nonlinear

__all__ = ["Frame", "NewtonOptions", "PathResult", "solve_path", "solve_nonlinear"]
