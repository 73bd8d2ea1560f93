"""Random Mikado networks: deposition, crossings, disc geometry, pruning.

Data flow: :mod:`~femnet.network.density` turns ``L/l_c`` into a stick
density, :mod:`~femnet.network.sticks` deposits sticks and finds crossings,
:mod:`~femnet.network.topology` turns crossings and boundary points into
load-bearing nodes and segments, and :mod:`~femnet.network.disc` builds the
paper's disc with a rigid circular wall around a random crosslink
(:mod:`~femnet.network.periodic`: the periodic box).  The result is a
:class:`~femnet.network.model.Network`.  :mod:`~femnet.network.graph` holds the
graph steps (components, representative nodes, segment contraction) that the
generators, problems and bulk share.
"""

from femnet.network.density import lc_over_L, nu_from_L_over_lc, stiffness
from femnet.network.disc import make_disc_network
from femnet.network.model import Network

__all__ = ["Network", "make_disc_network", "lc_over_L", "nu_from_L_over_lc", "stiffness"]
