"""The 3D network: :class:`Network3D`, the :class:`~femnet.network.model.Network`
data model with 3-vectors.

Array layout (every 2D key keeps its meaning; ``n`` nodes, ``m`` segments,
``nf`` filaments)::

    points            (n, 3) float   node positions in the box [0, W)^3
    segments          (m, 2) int     node indices, ordered along the filament (a -> b along +t)
    filament          (m,) int       filament of each segment
    boundary          (n,) bool      pinned nodes (translations fixed)
    filament_tangent  (nf, 3) float  unit tangent t of each filament
    filament_angle    (nf,) float    azimuth atan2(t_y, t_x) (the 2D angle for a planar fibre)
    shift             (m, 3) int     periodic image of node b seen from node a
    box               (3,) float     [Wx, Wy, Wz]
    crosslinks        str            every crosslink "hinged" (the generators') or "welded"
    end_offset        (m, 2, 3) float or None
                                     where each segment end sits relative to its node

The segment vector is ``points[b] + shift * box + end_offset[:, 1] -
points[a] - end_offset[:, 0]`` (without ``end_offset``: the 2D
:meth:`~femnet.network.model.SegmentGeometry.segment_vectors`).  An end
offset is a *translation tie*: the segment end translates with its node (and
the node's rotation dofs of that fibre apply) but sits ``end_offset`` away,
which keeps random rods exactly straight when the two rods of a crosslink
pass a distance apart (:mod:`femnet.network.rods3d`).  Everything that reads
the geometry through :meth:`Network3D.segment_vectors` (frame elements,
strains, affine tensors) sees the straight segments.  What differs from 2D: lengths use the 3D norm
(``Network.segment_lengths`` uses ``np.hypot`` of two components), ``fix`` has
four columns ``(x, y, z, theta)`` (``theta`` clamps all three rotations, the
problem-file convention), and :meth:`Network3D.n_axis` reads
``filament_tangent``.
"""

from dataclasses import dataclass, fields

import numpy as np

from femnet.network.model import Network


#: the crosslink kinds a generated 3D network can have, in the order of their codes
CROSSLINKS = ("hinged", "welded")


@dataclass
class Network3D(Network):
    filament_tangent: np.ndarray | None = None   #: (nf, 3) unit tangents
    capture: float = np.nan                     #: capture distance of random rods (nan: lattice)
    lattice: str = ""                           #: "sc" | "fcc" for lattices, "" for random rods
    spacing: float = np.nan                     #: lattice constant a (cubic cell side)
    n_rods: int = 0                             #: deposited rods before pruning
    end_offset: np.ndarray | None = None        #: (m, 2, 3) segment end minus node position
    crosslinks: str = "hinged"                  #: every crosslink's kind: "hinged" | "welded"

    def segment_vectors(self):
        """(m, 3) vectors from end a to end b of each segment (image shift and end offsets included)."""
        v = super().segment_vectors()
        if self.end_offset is not None:
            v = v + self.end_offset[:, 1] - self.end_offset[:, 0]
        return v

    dim = 3

    def segment_lengths(self):
        return np.linalg.norm(self.segment_vectors(), axis=1)

    @property
    def fix(self):
        """(n, 4) fixed dofs (x, y, z, theta): pinned nodes' translations, rotations free."""
        f = np.zeros((len(self.points), 4), bool)
        f[:, :3] = self.boundary[:, None]
        return f

    @property
    def joint(self):
        """(n,) crosslink codes of :data:`femnet.frame.dofs.JOINT_KINDS` (0 hinged, 1 welded):
        every crosslink :attr:`crosslinks`."""
        return np.full(len(self.points), CROSSLINKS.index(self.crosslinks), np.int8)

    def n_axis(self):
        """Unit tangent of the first filament through the origin."""
        return np.asarray(self.filament_tangent[self.origin_filaments[0]], dtype=float)

    def with_stiffness(self, l_b):
        """Same geometry with another bending length (kappa = mu l_b^2)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(l_b=float(l_b), kappa=self.mu * float(l_b) ** 2,
                      lam=self.l_c * (self.l_c / float(l_b)) ** (1 / 3))
        return Network3D(**values)


def azimuth(t):
    """(nf,) azimuth ``atan2(t_y, t_x)`` of (nf, 3) tangents (the 2D angle of a planar fibre)."""
    return np.arctan2(t[:, 1], t[:, 0])
