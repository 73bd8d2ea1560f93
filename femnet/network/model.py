"""The :class:`Network` dataclass: load-bearing geometry plus material constants.

Array layout (also the ``.npz`` keys, see :mod:`femnet.io.npz`)::

    points              (n, 2) float   node positions (crosslinks and wall points)
    segments            (m, 2) int     node indices of each load-bearing segment,
                                       ordered along its filament (a -> b along +t)
    filament            (m,) int       filament of each segment
    boundary            (n,) bool      pinned nodes (translations fixed, rotation free)
    filament_angle      (nf,) float    filament orientation; tangent t = (cos, sin)
    origin              int            node index of the origin crosslink (-1: none)
    origin_filaments     (2,) int      filaments through the origin; the first
                                       defines the paper's axis n
    shift               (m, 2) int     periodic image of node b seen from node a
                                       (zeros for a disc)
"""

from dataclasses import dataclass, field, fields

import numpy as np


class SegmentGeometry:
    """Sizes and segment vectors shared by every frame model (``points``,
    ``segments``, optional periodic ``shift``/``box``): the generated
    :class:`Network` and a user's :class:`~femnet.problem.model.Problem`."""

    @property
    def n_nodes(self):
        return len(self.points)

    @property
    def n_segments(self):
        return len(self.segments)

    def segment_vectors(self):
        """(m, 2) vectors from node a to node b of each segment (periodic image included)."""
        a, b = self.segments.T
        v = self.points[b] - self.points[a]
        if self.shift is not None and self.box is not None:
            v = v + self.shift * self.box
        return v

    def segment_lengths(self):
        """(m,) segment lengths (2D: ``hypot``, as always; 3D: the Euclidean norm)."""
        v = self.segment_vectors()
        return np.hypot(v[:, 0], v[:, 1]) if v.shape[1] == 2 else np.linalg.norm(v, axis=1)


@dataclass
class Network(SegmentGeometry):
    points: np.ndarray
    segments: np.ndarray
    filament: np.ndarray
    boundary: np.ndarray
    filament_angle: np.ndarray
    L: float = 1.0
    mu: float = 1.0
    l_b: float = np.nan
    kappa: float = np.nan
    l_c: float = np.nan          #: measured on the deposited sticks
    L_over_lc: float = np.nan    #: requested density
    lam: float = np.nan          #: nonaffinity length from the requested l_c and l_b
    R: float = np.nan            #: disc radius (nan for periodic networks)
    seed: int = -1
    origin: int = -1
    origin_filaments: np.ndarray = field(default_factory=lambda: np.array([-1, -1]))
    shift: np.ndarray | None = None
    box: np.ndarray | None = None
    n_contracted: int = 0        #: segments shorter than the threshold, made rigid
    min_segment: float = 0.0     #: that threshold
    n_redrawn: int = 0           #: rejected draws before one spanned the disc

    @property
    def fix(self):
        """(n, 3) fixed dofs (x, y, theta): wall points pinned, rotation free."""
        f = np.zeros((len(self.points), 3), bool)
        f[:, 0] = f[:, 1] = self.boundary
        return f

    @property
    def joint(self):
        """(n,) crosslink kinds (:mod:`femnet.frame.dofs`): every crosslink hinged."""
        return np.zeros(len(self.points), np.int8)

    @property
    def k_theta(self):
        return np.zeros(len(self.points))

    def n_axis(self):
        """Unit axis ``n`` of the first filament through the origin."""
        phi = self.filament_angle[self.origin_filaments[0]]
        return np.array([np.cos(phi), np.sin(phi)])

    def with_stiffness(self, l_b):
        """Same geometry with another bending length (kappa = mu l_b^2)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(l_b=float(l_b), kappa=self.mu * float(l_b) ** 2,
                      lam=self.l_c * (self.l_c / float(l_b)) ** (1 / 3))
        return Network(**values)
