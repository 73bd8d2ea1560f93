"""Final state of a nonlinear frame solve, with the keys of a linear solve.

:func:`solve_nonlinear` takes a :class:`~femnet.nonlinear.corotational.Frame`
(element arrays, however they were built: problem files, Mikado discs,
periodic boxes) plus the node maps needed to report per-node quantities,
follows the load path in ``steps`` equal load-factor increments to 1 and
returns a dict:

``displacement`` (n, 2)   node translations (fixed nodes: ``node_d0``, default 0)
``rotation`` (m, 2)       element end rotations ``theta_a, theta_b``
``axial_force`` (m,)      ``N = mu (l - l0) / l0`` (tension > 0)
``shear_force`` (m,)      ``V = -(M_a + M_b) / l`` (along the current normal)
``moment`` (m, 2)         end moments ``M_a, M_b`` on the element (counter-clockwise > 0)
``stretch_energy``, ``bend_energy`` (m,)
``reaction`` (n, 2)       support forces at fixed translations (0 at free ones; with the dead loads they sum to zero)
``path_load``, ``path_energy``, ``path_iterations`` (steps,) and the other
``path_*`` arrays of :class:`~femnet.nonlinear.newton.PathResult`, plus
``spring_energy`` (s,), ``residual`` (final relative residual force),
``convergence`` (text: the criteria met), ``x`` (n_dof,) the dof vector.
"""

import numpy as np

from femnet.errors import FemnetError
from femnet.frame.forces import nodal_sums
from femnet.nonlinear.newton import NewtonOptions, solve_path


def solve_nonlinear(frame, elem_nodes, trans, steps=10, node_d0=None, options=None):
    """Solve ``frame`` to load factor 1 in ``steps`` increments.

    Parameters
    ----------
    frame : Frame
    elem_nodes : (e, 2) node index of each element end
    trans : (n, 2) translation dofs of each node (-1: fixed)
    steps : int, number of equal load-factor increments (substeps are added as needed)
    node_d0 : (n, 2) prescribed translations of fixed nodes at load factor 1
    options : NewtonOptions (default: limit points raise FloppyNetworkError;
        ``arc_length=True``: continuation through them, the first step ``1/steps`` of
        the load, ``path_*`` one entry per arc-length step)
    """
    if int(steps) < 1:
        raise FemnetError(f"--steps must be >= 1 (got {steps})")
    elem_nodes = np.asarray(elem_nodes, dtype=np.int64)
    trans = np.asarray(trans, dtype=np.int64)
    n = len(trans)
    if elem_nodes.shape != (len(frame.vectors), 2) or trans.shape != (n, 2) \
            or elem_nodes.min(initial=0) < 0 or elem_nodes.max(initial=0) >= n:
        raise FemnetError("element node map and translation dofs do not match the frame")
    opts = options or NewtonOptions()
    res = solve_path(frame, np.arange(1, int(steps) + 1) / int(steps), opts)
    x, st = res.x, res.state
    stretch, bend, springs = frame.energies(st, x)
    disp = np.where(trans >= 0, x[np.maximum(trans, 0)], 0.0)
    if node_d0 is not None:
        disp = np.where(trans >= 0, disp, res.lam * np.asarray(node_d0, float).reshape(n, 2))
    node_f, _ = nodal_sums(elem_nodes, frame.element_forces(st), n)
    reaction = np.where(trans < 0, node_f, 0.0)
    out = dict(displacement=disp, rotation=st.d[:, [2, 5]], axial_force=st.N, shear_force=st.shear,
               moment=np.column_stack([st.Ma, st.Mb]), stretch_energy=stretch, bend_energy=bend,
               spring_energy=springs, reaction=reaction, residual=float(res.path["path_residual"][-1]),
               convergence=res.summary(), x=x)
    out.update(res.path)
    return out
