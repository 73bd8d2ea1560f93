"""The one result type of every linear solve, :class:`Solution`, and how a column of unknowns becomes one."""

from dataclasses import dataclass, field

import numpy as np

from femnet.frame.energy import midpoint_displacement, nodal_displacement
from femnet.frame.forces import frame_results
from femnet.frame.loads import LoadCase
from femnet.solvers.base import SolveInfo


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

    model: object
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



#: the :class:`Solution` fields that :func:`~femnet.frame.forces.frame_results` fills
#: (those of the other dimension stay None)
MEMBER_RESULTS = ("rotation", "axial_force", "shear_force", "moment", "torque", "end_force",
                  "end_moment", "stretch_energy", "bend_energy", "twist_energy", "spring_energy",
                  "reaction", "reaction_moment")



def solution(model, load, x, info, members=False):
    """The :class:`Solution` of ``load`` on the compiled ``model`` from the unknowns
    ``x``: displacements, and with ``members`` member forces, rotations,
    reactions, energies and midpoint displacements (energies alone are set by
    :meth:`~femnet.frame.factorized.Factorization.solutions`, for every column at once)."""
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
    return sol
