"""Load cases at a crosslink (by default the origin).

*Monopole*: a point force ``f`` on the origin crosslink at ``angle`` to the
axis ``n`` of its first filament (0: parallel, 90: perpendicular).

*Dipole* (the paper's motor step): the image of the origin on the first
filament is shifted by ``delta`` along that filament.  Only that filament's
segments at the origin feel it, as an imposed relative displacement
``d0 = delta * t`` of their origin end, so the elastic energy is
``1/2 (d + d0)^T K_e (d + d0)`` and the load is ``f = -sum_e K_e d0``.
The other filament through the origin is untouched.

*Active forces* (:class:`ActiveForces`): force pairs between two nodes and
the radial pull of a contracting inclusion, kept as their nodes and
magnitudes (not only as nodal forces) so that they can be evaluated in any
configuration: the linear solve evaluates them in the reference one, a
follower load in the current one.
"""

from dataclasses import dataclass, field, replace

import numpy as np

from femnet.errors import FemnetError
from femnet.frame.assembly import element_system, scatter


@dataclass
class LoadCase:
    """A right-hand side plus what is needed to evaluate its energy and reactions.

    ``rhs`` (n_dof,) generalised forces (nodal forces and moments minus
    ``sum_e P_e^T K_e d0_e``); ``force`` (n, dim) applied nodal forces;
    ``imposed`` maps element index -> (2 w,) imposed end displacement (dipole), or
    is a pair of arrays ``(idx (k,), d0 (k, 2 w))`` (see
    :func:`femnet.frame.energy.imposed_arrays`; ``w`` = 3 in 2D, 6 in 3D):
    supports, periodic strain; ``moment`` (n,) (2D) or (n, 3) (3D) applied
    moments summed per node (None: none); ``prescribed`` (n, dim)
    displacements of the supported translations (None: zero); ``nodal`` (n_dof,) the nodal forces and moments alone (None: the
    load has no imposed part, ``rhs``); ``description`` what the load is, as
    JSON-able values.
    """

    name: str
    rhs: np.ndarray
    force: np.ndarray
    imposed: dict | tuple = field(default_factory=dict)
    description: dict = field(default_factory=dict)
    moment: np.ndarray | None = None
    prescribed: np.ndarray | None = None
    nodal: np.ndarray | None = None
    active: "ActiveForces | None" = None   #: the pairs and radial forces within ``force``


@dataclass
class ActiveForces:
    """Force pairs and inclusion pulls by their nodes and magnitudes.

    ``pair_nodes`` (k, 2) int, ``pair_force`` (k,): pair ``(i, j)`` with
    ``F > 0`` (contractile) pulls ``i`` towards ``j`` and ``j`` towards ``i``,
    each with force ``F``, along the line between them; ``F < 0``
    (extensile) pushes them apart.  ``radial_nodes`` (p,) int,
    ``radial_group`` (p,) int, ``radial_centre`` (q, dim), ``radial_force``
    (q,): each node of group ``g`` is pulled towards ``radial_centre[g]``
    with force ``radial_force[g]`` (a node at the centre feels none), less
    the group's mean force, so that a group exerts no net force.  ``box``
    (dim,) or None: in a periodic box lines and radii are minimum images.
    """

    pair_nodes: np.ndarray
    pair_force: np.ndarray
    radial_nodes: np.ndarray
    radial_group: np.ndarray
    radial_centre: np.ndarray
    radial_force: np.ndarray
    box: np.ndarray | None = None

    @classmethod
    def empty(cls, dim, box=None):
        return cls(np.zeros((0, 2), np.int64), np.zeros(0), np.zeros(0, np.int64),
                   np.zeros(0, np.int64), np.zeros((0, dim)), np.zeros(0), box)

    def __len__(self):
        return len(self.pair_force) + len(self.radial_force)

    def _image(self, d):
        return d if self.box is None else d - self.box * np.round(d / self.box)

    def pair_vectors(self, points):
        """(k, dim) ``x_j - x_i`` of every pair in the configuration ``points`` (n, dim)."""
        i, j = self.pair_nodes.T
        return self._image(points[j] - points[i])

    def nodal(self, points):
        """(n, dim) nodal forces in the configuration ``points`` (n, dim)."""
        out = np.zeros_like(points, dtype=float)
        if len(self.pair_force):
            d = self.pair_vectors(points)
            fi = self.pair_force[:, None] * d / np.linalg.norm(d, axis=1)[:, None]
            np.add.at(out, self.pair_nodes[:, 0], fi)
            np.add.at(out, self.pair_nodes[:, 1], -fi)
        if len(self.radial_force):
            g = self.radial_group
            r = self._image(self.radial_centre[g] - points[self.radial_nodes])
            norm = np.linalg.norm(r, axis=1)
            unit = np.divide(r, norm[:, None], out=np.zeros_like(r), where=norm[:, None] > 0)
            f = self.radial_force[g][:, None] * unit
            q, dim = self.radial_centre.shape
            count = np.bincount(g, minlength=q)
            mean = np.stack([np.bincount(g, f[:, c], minlength=q) for c in range(dim)], axis=1)
            f -= (mean / np.maximum(count, 1)[:, None])[g]
            np.add.at(out, self.radial_nodes, f)
        return out

    def scaled(self, length, force):
        """The same forces in units ``length`` and ``force`` times larger
        (positions and box times ``length``, magnitudes times ``force``)."""
        return replace(self, pair_force=self.pair_force * force,
                       radial_centre=self.radial_centre * length,
                       radial_force=self.radial_force * force,
                       box=None if self.box is None else self.box * length)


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


def dipole_columns(net, dofs, nodes, filaments, delta=1.0, system=None, directions=None):
    """Motor steps at several crosslinks at once, one right-hand side each.

    Column ``c`` shifts the image of ``nodes[c]`` on ``filaments[c]`` by
    ``delta`` (scalar or (k,)) along ``directions[c]`` (k, dim) unit vectors,
    default (2D networks) that filament's tangent ``net.filament_angle`` (the
    mechanism of :func:`dipole_load`, vectorised over sources).

    Returns
    -------
    rhs : (n_dof, k) generalised forces
    elems : (p,) element indices (of ``system``) that feel a shift
    cols : (p,) the column each of them belongs to
    d0 : (p, 2 w) their imposed end displacements (``w`` = 3 in 2D, 6 in 3D)
    """
    nodes = np.asarray(nodes, dtype=np.int64)
    filaments = np.asarray(filaments, dtype=np.int64)
    system = system if system is not None else element_system(net, dofs)
    on = net.filament[None, :] == filaments[:, None]                     # (k, m)
    at_a = on & (net.segments[None, :, 0] == nodes[:, None])
    at_b = on & (net.segments[None, :, 1] == nodes[:, None])
    cols, segs = np.nonzero(at_a | at_b)
    end_b = at_b[cols, segs]
    elems = segs + (net.n_segments if dofs.mid is not None else 0) * end_b
    if directions is None:
        phi = net.filament_angle[filaments]
        directions = np.column_stack([np.cos(phi), np.sin(phi)])
    shift = (np.broadcast_to(np.asarray(delta, float), nodes.shape)[:, None] * directions)[cols]
    dim, w = dofs.dim, dofs.end_width
    d0 = np.zeros((len(elems), 2 * w))
    d0[end_b, w:w + dim] = shift[end_b]
    d0[~end_b, :dim] = shift[~end_b]
    fe = -np.einsum("eij,ej->ei", system.blocks(elems), d0)
    vals = np.zeros(fe.shape + (len(nodes),))
    vals[np.arange(len(elems)), :, cols] = fe
    rhs = scatter(system.edofs[elems], vals, dofs.n_dof)
    return rhs, elems, cols, d0


def dipole_load(net, dofs, delta=1.0, system=None, node=None, filament=None):
    """Motor step: shift the image of ``node`` (default the origin) on
    ``filament`` (default its first filament, ``n``) by ``delta``.

    ``imposed`` is keyed by element index of
    :func:`~femnet.frame.assembly.element_system` (with explicit midpoints
    only the half-segment next to the node feels the shift).
    """
    node = net.origin if node is None else int(node)
    filament = net.origin_filaments[0] if filament is None else int(filament)
    rhs, elems, _, d0 = dipole_columns(net, dofs, [node], [filament], delta, system)
    return LoadCase("dipole", rhs[:, 0], np.zeros((net.n_nodes, 2)),
                    imposed={int(e): d for e, d in zip(elems, d0)},
                    description=dict(load="dipole", delta=float(delta)))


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
