"""The compiled model and the one linear solve: load cases on one model, one factorization.

>>> from femnet.network import make_disc_network
>>> net = make_disc_network(29.1, R=1.0, seed=0, lam=0.191)
>>> sols = solve(net, [("monopole", {"angle": 90}), ("dipole", {})])

``model`` is anything the frame layer compiles (:func:`compile_model`, the
one way to a :class:`FrameModel`): a generated
:class:`~femnet.network.model.Network` (disc or periodic) or a user's
:class:`~femnet.problem.model.Problem`; a ready :class:`FrameModel` is used
as it is.  Loads are :class:`~femnet.frame.loads.LoadCase` objects (nodal
forces and moments, imposed end displacements: supports, periodic strain,
the motor dipole) or, for networks, ``(name, options)`` specs
(:func:`~femnet.frame.loads.make_load`).  Every load case gives one
:class:`~femnet.frame.solution.Solution`, the one result type of every
linear pipeline, from the model's one
:class:`~femnet.frame.factorized.Factorization`, which checks every column:
the solver's residual (<= 1e-10 by default) and, when energies are
computed, the energy balance.
"""

from dataclasses import dataclass, field

import numpy as np

from femnet.errors import FemnetError
from femnet.frame.assembly import ElementSystem, element_system
from femnet.frame.dofs import DofMap, make_dofs, model_dim
from femnet.frame.factorized import factorize
from femnet.frame.graph import component_roots
from femnet.frame.loads import make_load  # noqa: F401  (the name benchmarks and tests import here)
from femnet.frame.nullspace import fix_dofs, spin_fibres
from femnet.solvers.base import DEFAULT_SOLVER
from femnet.timing import stage


@dataclass
class FrameModel:
    """A network or problem compiled for the frame layer.

    ``geometry`` the model compiled (``points`` (n, dim), ``segments`` (m, 2),
    ``filament`` (m,), ``fix`` (n, dim + 1), ``joint``, ``k_theta`` (n,),
    ``mu``, ``kappa``, in 3D optionally ``kappa_t``); ``dofs`` its
    :class:`~femnet.frame.dofs.DofMap` (supports, crosslink kinds, springs);
    ``system`` the element blocks of its stiffness
    (:class:`~femnet.frame.assembly.ElementSystem`); ``spins`` (k,) the 3D
    fibres whose free spin about their own axis was removed
    (:func:`~femnet.frame.nullspace.remove_spins`; a load must put no torque
    on them).  Built once; every load case and the nonlinear
    :class:`~femnet.nonlinear.corotational.Frame` read it.
    """

    geometry: object
    dofs: DofMap
    system: ElementSystem
    spins: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))


def compile_model(model, midpoints=False, pinned=True, hold_clusters=False):
    """:class:`FrameModel` of ``model`` (``midpoints``: explicit midpoint nodes,
    the paper's discretisation; ``pinned=False`` ignores every support, for
    null-space tests, and keeps the 3D spins; ``hold_clusters``: the
    translations of the lowest node of every connected cluster of segments
    held too, the translations of a periodic network's fluctuation); a
    FrameModel is returned as it is.

    In 3D the free spin of every straight fibre between ball joints is removed
    (:func:`~femnet.frame.nullspace.remove_spins`): it stores no energy and
    carries no force, and the fibres are kept in ``spins``."""
    if isinstance(model, FrameModel):
        return model
    dofs = make_dofs(model, pinned=pinned, midpoints=midpoints)
    spins, fixed = np.zeros(0, np.int64), np.zeros(0, np.int64)
    if pinned and dofs.dim == 3:
        spins, fixed = spin_fibres(model, dofs)
    if hold_clusters:
        held = dofs.trans[component_roots(len(model.points), *model.segments.T)].ravel()
        fixed = np.concatenate([held[held >= 0], fixed])
    if len(fixed):
        dofs = fix_dofs(dofs, fixed)[0]
    return FrameModel(model, dofs, element_system(model, dofs), spins)


def solve(model, loads, solver=DEFAULT_SOLVER, midpoints=False, energies=True, members=False):
    """Solve several load cases on ``model`` with one factorization.

    Parameters
    ----------
    model : Network, Problem or FrameModel
    loads : list of LoadCase or ``(name, options)``
        networks: ``("monopole", {"angle": 90})``, ``("dipole", {})``
    solver : ``(name, options)`` for :func:`~femnet.solvers.make_solver`
        (the policy of :func:`~femnet.frame.factorized.solver_spec`)
    midpoints : keep explicit midpoint dofs (the paper's discretisation)
    energies : compute per-segment energies and check the energy balance
    members : also member forces, rotations and reactions (what a solution file holds)

    Returns
    -------
    list of Solution
    """
    geo = model.geometry if isinstance(model, FrameModel) else model
    if geo.n_segments == 0 or geo.fix[:, :model_dim(geo)].all():
        raise FemnetError("model has no free node")
    with stage("assemble"):
        fm = compile_model(model, midpoints)
    with stage("factor"):
        fz = factorize(fm, solver, columns=len(loads))
    return fz.solve(loads, energies, members)
