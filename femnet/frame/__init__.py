"""Hinged frame finite-element model of a filament network.

Each load-bearing segment is an Euler-Bernoulli beam plus an axial bar with
energy ``kappa/2 int w''^2 ds + mu/2 int u'^2 ds``.  Crosslinks are hinges:
filaments share translations there and keep their own rotation.
"""

from femnet.frame.assembly import assemble
from femnet.frame.dofs import DofMap, make_dofs
from femnet.frame.loads import LoadCase, dipole_load, monopole_load

__all__ = ["DofMap", "make_dofs", "assemble", "LoadCase", "monopole_load", "dipole_load"]
