"""The one linear solve: load cases on one compiled model, one factorization.

>>> from femnet.network import make_disc_network
>>> net = make_disc_network(29.1, R=1.0, seed=0, lam=0.191)
>>> sols = solve(net, [("monopole", {"angle": 90}), ("dipole", {})])

``model`` is anything the frame layer compiles (:func:`compile_model`): a
generated :class:`~femnet.network.model.Network` (disc or periodic) or a
user's :class:`~femnet.problem.model.Problem`; a ready :class:`FrameModel`
is used as it is.  Loads are :class:`~femnet.frame.loads.LoadCase` objects
(nodal forces and moments, imposed end displacements: supports, periodic
strain, the motor dipole) or, for networks, ``(name, options)`` specs
(:func:`make_load`).  Every load case gives one :class:`Solution`, the one
result type of every linear pipeline (networks and problem files alike).

Every solution is checked: the solver's residual (<= 1e-10 by default) and,
when energies are computed, the energy balance (:func:`check_energy`).
"""

from dataclasses import dataclass, field

import numpy as np

from femnet.errors import FemnetError, IllConditionedError
from femnet.frame.assembly import ElementSystem, element_system
from femnet.frame.dofs import DofMap, make_dofs, model_dim
from femnet.frame.energy import (element_displacements, imposed_arrays, midpoint_displacement,
                                 nodal_displacement, segment_energies, spring_energies)
from femnet.frame.forces import element_end_forces, frame_results
from femnet.frame.loads import LoadCase, dipole_load, monopole_load
from femnet.frame.nullspace import remove_spins
from femnet.solvers.base import DEFAULT_SOLVER, SolveInfo, make_solver
from femnet.timing import stage

#: relative tolerance of the energy-balance check (every linear solve)
ENERGY_TOL = 1e-8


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


def compile_model(model, midpoints=False, pinned=True):
    """:class:`FrameModel` of ``model`` (``midpoints``: explicit midpoint nodes,
    the paper's discretisation; ``pinned=False`` ignores every support, for
    null-space tests, and keeps the 3D spins); a FrameModel is returned as it is.

    In 3D the free spin of every straight fibre between ball joints is removed
    (:func:`~femnet.frame.nullspace.remove_spins`): it stores no energy and
    carries no force, and the fibres are kept in ``spins``."""
    if isinstance(model, FrameModel):
        return model
    dofs = make_dofs(model, pinned=pinned, midpoints=midpoints)
    spins = np.zeros(0, np.int64)
    if pinned and dofs.dim == 3:
        dofs, spins = remove_spins(model, dofs)
    return FrameModel(model, dofs, element_system(model, dofs), spins)


@dataclass
class Solution:
    """One load case solved on one model: the result of every linear solve.

    Arrays (n nodes, m segments, p pairs of fibres on rotational springs,
    dim 2 or 3; conventions of :mod:`femnet.frame.forces`):

    ``displacement`` (n, dim)
        total node translations (prescribed values at supported nodes)
    ``stretch_energy``, ``bend_energy`` (m,), ``spring_energy`` (p,)
        energies (None when not computed); 3D adds ``twist_energy`` (m,)
    ``rotation`` (m, 2) (3D: (m, 2, 3) rotation vectors), ``axial_force`` (m,)
        end rotations and member forces (None unless ``members``); 2D adds
        ``shear_force`` (m,), ``moment`` (m, 2), 3D ``torque`` (m,),
        ``end_force``, ``end_moment`` (m, 2, 3) (None in the other dimension)
    ``reaction`` (n, dim), ``reaction_moment`` (n,) (3D: (n, 3))
        forces and moments the supports exert (zero at free dofs)
    ``applied_force`` (n, dim)
        the nodal forces applied (a dipole applies none)
    ``midpoint_displacement`` (m, dim)
        exact midpoint translations of every segment (with ``members``;
        :func:`~femnet.frame.energy.midpoint_displacement`)

    ``x`` (n_dof,) the unknowns, ``model`` the compiled model, ``load`` the
    :class:`~femnet.frame.loads.LoadCase`, ``info`` the solver's
    :class:`~femnet.solvers.base.SolveInfo`, ``notes`` what femnet did to the
    problem on the way (counter-forces, contracted segments, ...), ``source``
    the network or problem as the user gave it (None: ``model.geometry``; a
    problem solved in its own units or with contracted segments is compiled
    from a transformed copy, and the solution is mapped back to ``source``),
    ``status`` ``ok`` or ``unstable`` (a nonlinear state that is not a minimum).
    """

    model: FrameModel
    load: LoadCase
    x: np.ndarray
    info: SolveInfo
    displacement: np.ndarray
    stretch_energy: np.ndarray | None = None
    bend_energy: np.ndarray | None = None
    spring_energy: np.ndarray | None = None
    rotation: np.ndarray | None = None
    axial_force: np.ndarray | None = None
    shear_force: np.ndarray | None = None
    moment: np.ndarray | None = None
    twist_energy: np.ndarray | None = None
    torque: np.ndarray | None = None
    end_force: np.ndarray | None = None
    end_moment: np.ndarray | None = None
    reaction: np.ndarray | None = None
    reaction_moment: np.ndarray | None = None
    midpoint_displacement: np.ndarray | None = None
    notes: list = field(default_factory=list)
    source: object = None
    #: ``ok``, or ``unstable``: a nonlinear solve whose final state has negative
    #: eigenvalues of the tangent (the primary branch kept past a bifurcation)
    status: str = "ok"

    @property
    def geometry(self):
        """The network or problem as given (``source``), else the compiled one."""
        return self.model.geometry if self.source is None else self.source

    @property
    def dofs(self):
        return self.model.dofs

    @property
    def system(self):
        return self.model.system

    @property
    def applied_force(self):
        return self.load.force

    @property
    def energy(self):
        e = float(self.stretch_energy.sum() + self.bend_energy.sum())
        for part in (self.twist_energy, self.spring_energy):
            e += float(part.sum()) if part is not None else 0.0
        return e

    @property
    def residual(self):
        return float(np.max(self.info.residual))


def make_load(net, dofs, spec, system=None):
    """A :class:`LoadCase` from ``(name, options)`` (a network's ``monopole``
    or ``dipole`` at its origin crosslink) or a ready LoadCase."""
    if isinstance(spec, LoadCase):
        return spec
    name, opts = (spec, {}) if isinstance(spec, str) else spec
    if name not in ("monopole", "dipole"):
        raise FemnetError(f"unknown load {name!r} (choose monopole or dipole)")
    if getattr(net, "origin", -1) < 0:
        raise FemnetError("network has no origin crosslink to load")
    if name == "monopole":
        return monopole_load(net, dofs, **opts)
    return dipole_load(net, dofs, system=system, **opts)


def check_energy(system, load, x, energy):
    r"""Raise :class:`~femnet.errors.IllConditionedError` unless the energy
    ``energy`` equals the work of the load (Clapeyron, to :data:`ENERGY_TOL`).

    With nodal loads ``f`` and imposed end displacements ``d0`` (supports,
    periodic strain, a dipole), ``E = 1/2 x.f + 1/2 sum_e d0_e . K_e d_e``,
    ``d_e = P_e x + d0_e``; ``f = rhs + P^T K d0`` is recovered from the
    right-hand side.  A dipole's two terms nearly cancel on soft networks, so
    the rounding error is measured against ``|w1| + |w2|`` and the unrelaxed
    energy ``1/2 d0.K d0``, whichever is larger.
    """
    idx, d0 = imposed_arrays(load.imposed, system.edofs.shape[1])
    w1 = 0.5 * float(load.rhs @ x)
    w2 = unrelaxed = 0.0
    if len(idx):
        kd0 = element_end_forces(system, d0) if len(idx) == len(system.k) else \
            np.einsum("eij,ej->ei", system.blocks(idx), d0)
        px = element_displacements(system.edofs[idx], x)
        w1 += 0.5 * float(np.sum(kd0 * px))
        w2 = 0.5 * float(np.sum(kd0 * (px + d0)))
        unrelaxed = 0.5 * float(np.sum(kd0 * d0))
    scale = max(abs(w1) + abs(w2), unrelaxed, abs(energy), 1e-300)
    if abs(energy - w1 - w2) > ENERGY_TOL * scale:
        raise IllConditionedError(f"energy balance violated for {load.name}: E = {energy:.6e}, "
                                  f"work {w1 + w2:.6e}")


def solve(model, loads, solver=DEFAULT_SOLVER, midpoints=False, energies=True, members=False):
    """Solve several load cases on ``model`` with one factorization.

    Parameters
    ----------
    model : Network, Problem or FrameModel
    loads : list of LoadCase or ``(name, options)``
        networks: ``("monopole", {"angle": 90})``, ``("dipole", {})``
    solver : ``(name, options)`` for :func:`~femnet.solvers.make_solver`
        (``amg`` gets the rigid-body modes, ``auto`` them and the number of loads)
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
        dofs, K = fm.dofs, fm.system
        name, opts = (solver, {}) if isinstance(solver, str) else solver
        if name in ("amg", "auto") and "B" not in opts:
            from femnet.frame.nullspace import network_rigid_body_modes
            opts = (dict(opts, B=network_rigid_body_modes(geo, dofs)) if name == "amg" else
                    {"columns": len(loads), "B": lambda: network_rigid_body_modes(geo, dofs), **opts})
    with stage("factor"):
        factor = make_solver(K, (name, opts))
    with stage("assemble"):                     # after the factor: not alive at its peak
        cases = [make_load(geo, dofs, spec, K) for spec in loads]
        B = np.empty((dofs.n_dof, len(cases)), order="F")
        for j, case in enumerate(cases):            # one copy of the loads: rhs become B's columns
            B[:, j] = case.rhs
            case.rhs = B[:, j]
    with stage("solve"):
        X, info = factor.solve(B)
    out = []
    with stage("energy"):
        for j, case in enumerate(cases):
            out.append(solution(fm, case, X[:, j], info, energies, members))
    return out


#: the :class:`Solution` fields that :func:`~femnet.frame.forces.frame_results` fills
#: (those of the other dimension stay None)
MEMBER_RESULTS = ("rotation", "axial_force", "shear_force", "moment", "torque", "end_force",
                  "end_moment", "stretch_energy", "bend_energy", "twist_energy", "spring_energy",
                  "reaction", "reaction_moment")


def solution(model, load, x, info, energies=True, members=False):
    """The :class:`Solution` of ``load`` on the compiled ``model`` from the unknowns ``x``."""
    geo, dofs, system = model.geometry, model.dofs, model.system
    u = nodal_displacement(geo, dofs, x)
    if load.prescribed is not None:
        u = np.where(np.asarray(geo.fix, bool)[:, :dofs.dim], load.prescribed, u)
    sol = Solution(model, load, x, info, u)
    if members:
        res = frame_results(geo, dofs, system, x, load.imposed, load.force, load.moment)
        for k in MEMBER_RESULTS:
            setattr(sol, k, res.get(k))
        sol.midpoint_displacement = midpoint_displacement(geo, dofs, x, load, system,
                                                          res["d"])[:geo.n_segments]
    elif energies:
        sol.stretch_energy, sol.bend_energy, sol.twist_energy = segment_energies(
            geo, dofs, x, load, system)
        sol.spring_energy = spring_energies(dofs, x)
    if energies or members:
        check_energy(system, load, x, sol.energy)
    return sol
