"""Solve load cases on one network: one factorization serves them all.

>>> from femnet.network import make_disc_network
>>> net = make_disc_network(29.1, R=1.0, seed=0, lam=0.191)
>>> sols = solve_loads(net, [("monopole", {"angle": 90}), ("dipole", {})])

Every solution is checked: the solver's residual (<= 1e-10 by default) and,
when energies are computed, energy balance ``E = 1/2 f.u`` (monopole) or
``E = 1/2 d0.K d0 - 1/2 f.u`` (dipole, ``f = -K d0``).
"""

from dataclasses import dataclass

import numpy as np

from femnet.errors import FemnetError, IllConditionedError
from femnet.frame.assembly import ElementSystem, element_system
from femnet.frame.dofs import DofMap, make_dofs
from femnet.frame.energy import imposed_arrays, nodal_displacement, segment_energies
from femnet.frame.loads import LoadCase, dipole_load, monopole_load
from femnet.solvers.base import SolveInfo, make_solver
from femnet.timing import stage

#: default solver, chosen from the measurements in docs/performance.md
DEFAULT_SOLVER = ("cholmod", {})
#: relative tolerance of the energy-balance check
ENERGY_TOL = 1e-8


@dataclass
class Solution:
    """One load case solved on one network.

    ``x`` (n_dof,) all dofs; ``displacement`` (n, 2) node translations;
    ``stretch_energy``/``bend_energy`` (m,) per segment (None if not asked).
    ``system`` the element blocks of the stiffness (shared by all load cases).
    """

    load: LoadCase
    x: np.ndarray
    displacement: np.ndarray
    info: SolveInfo
    dofs: DofMap
    system: ElementSystem
    stretch_energy: np.ndarray | None = None
    bend_energy: np.ndarray | None = None

    @property
    def energy(self):
        return float(self.stretch_energy.sum() + self.bend_energy.sum())


def make_load(net, dofs, spec, system=None):
    """A :class:`LoadCase` from ``(name, options)`` or a ready LoadCase."""
    if isinstance(spec, LoadCase):
        return spec
    name, opts = (spec, {}) if isinstance(spec, str) else spec
    if net.origin < 0:
        raise FemnetError("network has no origin crosslink to load")
    if name == "monopole":
        return monopole_load(net, dofs, **opts)
    if name == "dipole":
        return dipole_load(net, dofs, system=system, **opts)
    raise FemnetError(f"unknown load {name!r} (choose monopole or dipole)")


def work_energy(system, load, x):
    """Energy from the load alone, for the balance check: ``(E, scale)``.

    Monopole ``E = 1/2 f.u``.  Dipole ``E = 1/2 d0.K d0 - 1/2 f.u`` (``f = -K d0``);
    its two terms nearly cancel for soft networks, so the rounding error is
    relative to ``scale = 1/2 d0.K d0``, the energy before relaxation.
    """
    e = 0.5 * float(load.rhs @ x)
    idx, d0 = imposed_arrays(load.imposed)
    if not len(idx):
        return e, abs(e)
    unrelaxed = 0.5 * float(np.einsum("ei,eij,ej->", d0, system.blocks(idx), d0))
    return unrelaxed - e, unrelaxed


def solve_loads(net, loads, solver=DEFAULT_SOLVER, midpoints=False, energies=True):
    """Solve several load cases with one factorization.

    Parameters
    ----------
    net : Network
    loads : list of ``(name, options)`` e.g. ``("monopole", {"angle": 90})``
    solver : ``(name, options)`` for :func:`~femnet.solvers.make_solver`
    midpoints : keep explicit midpoint dofs (the paper's discretisation)
    energies : compute per-segment energies and check energy balance

    Returns
    -------
    list of Solution
    """
    if net.n_segments == 0 or net.fix[:, :2].all():
        raise FemnetError("network has no free crosslink")
    with stage("assemble"):
        dofs = make_dofs(net, midpoints=midpoints)
        K = element_system(net, dofs)
        name, opts = (solver, {}) if isinstance(solver, str) else solver
        if name == "amg" and "B" not in opts:
            from femnet.frame.nullspace import network_rigid_body_modes
            opts = dict(opts, B=network_rigid_body_modes(net, dofs))
    with stage("factor"):
        factor = make_solver(K, (name, opts))
    with stage("assemble"):                     # after the factor: not alive at its peak
        cases = [make_load(net, dofs, spec, K) for spec in loads]
        B = np.empty((dofs.n_dof, len(cases)), order="F")
        for j, case in enumerate(cases):            # one copy of the loads: rhs become B's columns
            B[:, j] = case.rhs
            case.rhs = B[:, j]
    with stage("solve"):
        X, info = factor.solve(B)
    out = []
    with stage("energy"):
        for j, case in enumerate(cases):
            x = X[:, j]
            sol = Solution(case, x, nodal_displacement(net, dofs, x), info, dofs, K)
            if energies:
                sol.stretch_energy, sol.bend_energy = segment_energies(net, dofs, x, case, K)
                w, scale = work_energy(K, case, x)
                if abs(sol.energy - w) > ENERGY_TOL * max(scale, 1e-300):
                    raise IllConditionedError(
                        f"energy balance violated for {case.name}: E = {sol.energy:.6e}, "
                        f"work {w:.6e}")
            out.append(sol)
    return out
