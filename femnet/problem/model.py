r"""The :class:`Problem`: any 2D or 3D fibre network with its supports and loads.

This is the one data model between network generation and mechanics: the
Mikado disc and periodic generators produce it (:mod:`femnet.problem.convert`),
problem files (:mod:`femnet.io.problemfile`), fibre tables
(:mod:`femnet.io.fibres`, built by :mod:`femnet.problem.fibres`) and networkx
graphs (:mod:`femnet.problem.nx`) are read into it, and the frame layer (:mod:`femnet.frame`) consumes it.

Array layout (n nodes, m segments, nf fibres; "fibre" = "filament"; ``dim``
2 or 3, the columns of ``points``):

``points`` (n, dim) float
    node positions
``segments`` (m, 2) int
    node indices ``a -> b``, fibre by fibre in node order
``filament`` (m,) int
    fibre of each segment
``fibre_start`` (nf + 1,) int
    segments of fibre f are ``fibre_start[f]:fibre_start[f+1]``
``fibre_mu``, ``fibre_kappa`` (nf,) float
    stretching modulus mu (force) and bending modulus kappa (force x length^2)
``fibre_kappa_t`` (nf,) float or None
    3D: torsion modulus kappa_t = GJ (force x length^2); None: the default
    :data:`~femnet.frame.elements.KAPPA_T_RATIO` ``kappa`` (2D: unused)
``joint`` (n,) int8, ``k_theta`` (n,) float
    crosslink kind (0 hinged, 1 welded, 2 spring) and the rotational spring
    constant of spring crosslinks
``fix`` (n, dim + 1) bool, ``prescribed`` (n, dim) float
    supports (x, y, theta fixed; 3D x, y, z, theta, where theta clamps all
    three rotation components) and the displacement of the fixed
    translations (0: plain support)
``force`` (n, dim) float
    applied nodal forces
``moment_node``, ``moment_fibre`` (k,), ``moment_value`` (k,) (2D) or (k, 3) (3D)
    applied moments (3D: moment vectors) on the rotation of fibre
    ``moment_fibre`` at ``moment_node``
``dipole_node``, ``dipole_fibre``, ``dipole_delta`` (k,)
    motor dipoles (the paper's motor step): the image of ``dipole_node`` on
    ``dipole_fibre`` is shifted by ``dipole_delta`` along that fibre's unit
    tangent there, an imposed end displacement of the fibre's segments at the
    node (:func:`femnet.frame.loads.dipole_columns`); no force is applied
``pair_nodes`` (k, 2) int, ``pair_force`` (k,)
    force pairs (:class:`~femnet.frame.loads.ActiveForces`): ``F > 0``
    pulls the two nodes towards each other along the line between them
    (contractile), ``F < 0`` pushes them apart (extensile)
``cell_centre`` (c, 2), ``cell_radius``, ``cell_angle`` (degrees), ``cell_force`` (c,), ``cell_pairs`` (c,) int
    isotropic cells (2D): ``cell_pairs`` force pairs of force ``cell_force``
    along diameters at ``cell_angle + 180 k / cell_pairs`` degrees, each
    between the free nodes nearest to ``centre +- radius (cos, sin)``
    (:func:`femnet.problem.active.cell_pairs`)
``inclusion_centre`` (q, dim), ``inclusion_radius``, ``inclusion_value`` (q,), ``inclusion_imposed`` (q,) bool
    contracting inclusions on the free nodes within ``radius`` of
    ``centre``: a pull of ``value`` on each towards the centre less their
    mean (a force), or with ``imposed`` the displacement ``-value (x -
    centre)`` (a contraction strain; the nodes become supports)
``box`` (dim,) float or None, ``shift`` (m, dim) int or None
    periodic box ``(Wx, Wy)`` (3D ``(Wx, Wy, Wz)``); segment ``a -> b`` joins
    ``a`` to the image ``b + shift * box`` (componentwise)
``strain`` (dim, dim) float or None
    macroscopic displacement gradient ``E``: the image moves by
    ``u_b + E (shift * box)``

Units are the user's: answers come in them.  (The linear solve works in the
problem's own units, lengths, moduli and loads divided by powers of two near
their medians, which is exact: :func:`femnet.problem.linear.problem_units`.)
For generated networks they are ``L = mu = 1``.
"""

from dataclasses import dataclass, field, replace

import numpy as np

from femnet.frame.dofs import HINGED
from femnet.frame.elements import torsion_modulus
from femnet.network.model import SegmentGeometry


@dataclass
class Problem(SegmentGeometry):
    """A frame problem: geometry, moduli, crosslink kinds, supports, loads."""

    points: np.ndarray
    segments: np.ndarray
    filament: np.ndarray
    fibre_start: np.ndarray
    fibre_mu: np.ndarray
    fibre_kappa: np.ndarray
    joint: np.ndarray
    k_theta: np.ndarray
    fix: np.ndarray
    prescribed: np.ndarray
    force: np.ndarray
    moment_node: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    moment_fibre: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    moment_value: np.ndarray = field(default_factory=lambda: np.zeros(0))
    dipole_node: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    dipole_fibre: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    dipole_delta: np.ndarray = field(default_factory=lambda: np.zeros(0))
    box: np.ndarray | None = None
    shift: np.ndarray | None = None
    strain: np.ndarray | None = None
    closed: np.ndarray | None = None   #: (nf,) bool, fibre returns to its first node
    metadata: dict = field(default_factory=dict)
    fibre_kappa_t: np.ndarray | None = None   #: (nf,) 3D torsion moduli (None: the default)
    pair_nodes: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    pair_force: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cell_centre: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    cell_radius: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cell_angle: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cell_force: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cell_pairs: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    inclusion_centre: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    inclusion_radius: np.ndarray = field(default_factory=lambda: np.zeros(0))
    inclusion_value: np.ndarray = field(default_factory=lambda: np.zeros(0))
    inclusion_imposed: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))

    @property
    def n_fibres(self):
        return len(self.fibre_start) - 1

    @property
    def periodic(self):
        return self.box is not None

    @property
    def dim(self):
        """2 or 3: the columns of ``points``."""
        return self.points.shape[1]

    @property
    def mu(self):
        """(m,) stretching modulus of every segment (from its fibre)."""
        return self.fibre_mu[self.filament]

    @property
    def kappa(self):
        """(m,) bending modulus of every segment (from its fibre)."""
        return self.fibre_kappa[self.filament]

    @property
    def kappa_t(self):
        """(m,) torsion modulus of every segment (3D; from its fibre, default
        :data:`~femnet.frame.elements.KAPPA_T_RATIO` ``kappa``)."""
        return torsion_modulus(self.kappa, None if self.fibre_kappa_t is None else
                               self.fibre_kappa_t[self.filament])

    def fibre_nodes(self, f):
        """Node chain of fibre ``f`` (closed fibres repeat their first node)."""
        s = self.segments[self.fibre_start[f]:self.fibre_start[f + 1]]
        return np.concatenate([s[:, 0], s[-1:, 1]])

    def with_loads(self, force=None, prescribed=None, fix=None, strain=None):
        """A copy with other loads or supports (geometry shared)."""
        out = replace(self)
        if force is not None:
            out.force = np.asarray(force, float)
        if prescribed is not None:
            out.prescribed = np.asarray(prescribed, float)
        if fix is not None:
            out.fix = np.asarray(fix, bool)
        if strain is not None:
            out.strain = np.asarray(strain, float)
        return out

    @classmethod
    def from_fibres(cls, points, fibres, mu=1.0, kappa=1.0, box=None, shifts=None,
                    joint="hinged", k_theta=0.0, kappa_t=None):
        """A problem from node positions and fibre node chains, no supports or loads.

        Parameters
        ----------
        points : (n, dim) array_like (dim 2 or 3)
        fibres : list of int sequences, the node chain of each fibre
        mu, kappa : float or (nf,) per-fibre moduli
        box : (dim,) or None, periodic box
        shifts : list of (len(chain) - 1, dim) int arrays, per-segment image shifts
        joint : ``"hinged"`` | ``"welded"`` | ``"spring"``, every crosslink's kind
        k_theta : spring constant of spring crosslinks
        kappa_t : None (the default torsion modulus) or float or (nf,) (3D)
        """
        chains = [np.asarray(c, np.int64) for c in fibres]
        flat = np.concatenate(chains) if chains else np.zeros(0, np.int64)
        shift = None
        dim = np.shape(points)[1]
        if box is not None and shifts is not None:
            shift = np.concatenate([np.asarray(s, np.int64).reshape(-1, dim) for s in shifts])
        return cls.from_chains(points, flat, np.array([len(c) for c in chains], np.int64), mu,
                               kappa, box=box, shift=shift, joint=joint, k_theta=k_theta,
                               kappa_t=kappa_t)

    @classmethod
    def from_chains(cls, points, flat, lens, mu=1.0, kappa=1.0, box=None, shift=None,
                    joint="hinged", k_theta=0.0, kappa_t=None):
        """Like :meth:`from_fibres` with the chains concatenated: ``flat`` (sum
        of ``lens``,) node indices, ``lens`` (nf,) nodes per fibre, ``shift``
        (m, dim) per-segment image shifts or None."""
        from femnet.frame.dofs import JOINT_KINDS
        points = np.asarray(points, float)
        dim = points.shape[1]
        flat, lens = np.asarray(flat, np.int64), np.asarray(lens, np.int64)
        ends = np.cumsum(lens)
        head = np.ones(len(flat), bool)
        head[ends - 1] = False                                # a chain's last node starts nothing
        seg = np.column_stack([flat[head], flat[np.nonzero(head)[0] + 1]])
        nf, n = len(lens), len(points)
        if box is not None and shift is None:
            shift = np.zeros((len(seg), dim), np.int64)
        return cls(points=points, segments=seg, filament=np.repeat(np.arange(nf), lens - 1),
                   fibre_start=np.concatenate([[0], np.cumsum(lens - 1)]),
                   fibre_mu=np.broadcast_to(np.asarray(mu, float), (nf,)).copy(),
                   fibre_kappa=np.broadcast_to(np.asarray(kappa, float), (nf,)).copy(),
                   joint=np.full(n, JOINT_KINDS[joint], np.int8), k_theta=np.full(n, float(k_theta)),
                   fix=np.zeros((n, dim + 1), bool), prescribed=np.zeros((n, dim)),
                   force=np.zeros((n, dim)), moment_value=np.zeros((0,) + (3,) * (dim == 3)),
                   box=None if box is None else np.asarray(box, float),
                   shift=None if box is None else np.asarray(shift, np.int64),
                   closed=flat[ends - lens] == flat[ends - 1],
                   fibre_kappa_t=None if kappa_t is None else
                   np.broadcast_to(np.asarray(kappa_t, float), (nf,)).copy())

    @classmethod
    def read(cls, path, **kwargs):
        """Read a problem file (``.json``, :mod:`femnet.io.problemfile`) or a
        generated network (``.npz``, converted by
        :func:`femnet.problem.convert.network_to_problem` with ``kwargs``)."""
        import os
        if os.fspath(path).endswith(".npz"):
            from femnet.io.npz import load_network
            from femnet.problem.convert import network_to_problem
            return network_to_problem(load_network(path), **kwargs)
        if kwargs:
            from femnet.errors import FemnetError
            raise FemnetError(f"{', '.join(kwargs)}: options of a network (.npz), not of {path}")
        from femnet.io.problemfile import read_problem
        return read_problem(path)

    def write(self, path):
        """Write as a ``.json`` problem file (:mod:`femnet.io.problemfile`)."""
        from femnet.io.problemfile import write_problem
        write_problem(path, self)


def node_fibre_pairs(node, fibre):
    """(p, 2) distinct ``(node, fibre)`` pairs of incidences ``node``, ``fibre``
    (k,): a fibre passing a node twice (a closed fibre's first node) counts once."""
    return np.unique(np.column_stack([node, fibre]), axis=0)


def crosslink_nodes(problem):
    """(n,) bool: nodes on two or more fibres (the crosslinks)."""
    pair = node_fibre_pairs(problem.segments.ravel(), np.repeat(problem.filament, 2))
    return np.bincount(pair[:, 0], minlength=problem.n_nodes) >= 2


__all__ = ["Problem", "crosslink_nodes", "HINGED"]
