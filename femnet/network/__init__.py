"""Random Mikado networks: deposition, crossings, disc geometry, pruning.

Data flow: :mod:`~femnet.network.density` turns ``L/l_c`` into a stick
density, :mod:`~femnet.network.sticks` deposits sticks and finds crossings,
:mod:`~femnet.network.topology` turns crossings and boundary points into
load-bearing nodes and segments, and :mod:`~femnet.network.disc` builds the
paper's disc with a rigid circular wall around a random crosslink
(:mod:`~femnet.network.periodic`: the periodic box).  The result is a
:class:`~femnet.network.model.Network`.  :mod:`~femnet.frame.graph` holds the
graph steps (components, representative nodes, segment contraction) that the
generators, problems and bulk share.

In 3D: :mod:`~femnet.network.rods3d` (random rods crosslinked
within a capture distance) and :mod:`~femnet.network.lattice3d` (SC and FCC
lattices with bond dilution) return a :class:`~femnet.network.model3d.Network3D`.
"""

from femnet.network.density import lc_over_L, nu_from_L_over_lc, stiffness
from femnet.network.disc import make_disc_network
from femnet.network.lattice3d import fcc, simple_cubic
from femnet.network.model import Network
from femnet.network.model3d import Network3D
from femnet.network.rods3d import make_rod_network

__all__ = ["Network", "make_disc_network", "lc_over_L", "nu_from_L_over_lc", "stiffness",
           "Network3D", "make_rod_network", "simple_cubic", "fcc"]
