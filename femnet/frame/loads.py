"""Load cases at the origin crosslink.

*Monopole*: a point force ``f`` on the origin crosslink at ``angle`` to the
axis ``n`` of its first filament (0: parallel, 90: perpendicular).

*Dipole* (the paper's motor step): the image of the origin on the first
filament is shifted by ``delta`` along that filament.  Only that filament's
segments at the origin feel it, as an imposed relative displacement
``d0 = delta * t`` of their origin end, so the elastic energy is
``1/2 (d + d0)^T K_e (d + d0)`` and the load is ``f = -sum_e K_e d0``.
The other filament through the origin is untouched.
"""

from dataclasses import dataclass, field

import numpy as np

from femnet.frame.assembly import element_system, scatter


@dataclass
class LoadCase:
    """A right-hand side plus what is needed to evaluate its energy.

    ``rhs`` (n_dof,) generalised forces; ``force`` (n, 2) applied nodal forces;
    ``imposed`` maps element index -> (6,) imposed end displacement (dipole), or
    is a pair of arrays ``(idx (k,), d0 (k, 6))`` (see
    :func:`femnet.frame.energy.imposed_arrays`).
    """

    name: str
    rhs: np.ndarray
    force: np.ndarray
    imposed: dict | tuple = field(default_factory=dict)
    description: dict = field(default_factory=dict)


def monopole_load(net, dofs, angle=0.0, f=1.0):
    """Point force of magnitude ``f`` at ``angle`` degrees from ``n``."""
    phi = np.arctan2(*net.n_axis()[::-1]) + np.deg2rad(angle)
    fvec = f * np.array([np.cos(phi), np.sin(phi)])
    rhs = np.zeros(dofs.n_dof)
    td = dofs.trans[net.origin]
    rhs[td] = fvec
    force = np.zeros((net.n_nodes, 2))
    force[net.origin] = fvec
    return LoadCase(f"monopole_{angle:g}", rhs, force,
                    description=dict(load="monopole", angle_deg=float(angle), f=float(f)))


def dipole_segments(net):
    """Segments of the first origin filament that end at the origin, and whether
    the origin is their b end."""
    o, fil = net.origin, net.origin_filaments[0]
    on = net.filament == fil
    at_a = on & (net.segments[:, 0] == o)
    at_b = on & (net.segments[:, 1] == o)
    return np.nonzero(at_a | at_b)[0], at_b[at_a | at_b]


def dipole_load(net, dofs, delta=1.0, system=None):
    """Motor step: shift the origin's image on filament ``n`` by ``delta``.

    ``imposed`` is keyed by element index of
    :func:`~femnet.frame.assembly.element_system` (with explicit midpoints
    only the half-segment next to the origin feels the shift).
    """
    segs, end_b = dipole_segments(net)
    system = system if system is not None else element_system(net, dofs)
    elems = segs + (net.n_segments if dofs.mid is not None else 0) * end_b
    shift = delta * net.n_axis()
    d0 = np.zeros((len(elems), 6))
    d0[end_b, 3:5] = shift
    d0[~end_b, 0:2] = shift
    fe = -np.einsum("eij,ej->ei", system.blocks(elems), d0)
    rhs = scatter(system.edofs[elems], fe, dofs.n_dof)
    return LoadCase("dipole", rhs, np.zeros((net.n_nodes, 2)),
                    imposed={int(e): d for e, d in zip(elems, d0)},
                    description=dict(load="dipole", delta=float(delta)))
