"""The frame layer: every network and problem, compiled, solved once.

A model (a generated :class:`~femnet.network.model.Network` or a user's
:class:`~femnet.problem.model.Problem`, 2D or 3D) is compiled to a
:class:`~femnet.frame.response.FrameModel`: the dof map
(:mod:`femnet.frame.dofs`: supports, hinged / welded / spring crosslinks), the
element blocks of its stiffness (:mod:`femnet.frame.elements`: axial bar +
Euler-Bernoulli beam, + St-Venant torsion in 3D; :mod:`femnet.frame.assembly`).
Loads are :class:`~femnet.frame.loads.LoadCase` columns (nodal forces and
moments, imposed end displacements: supports, periodic strain, the motor
dipole); :func:`~femnet.frame.factorized.factorize` factorizes once
(``femnet.solve`` for a model and its loads) and returns
one :class:`~femnet.frame.solution.Solution` per load (member forces,
energies, reactions: :mod:`femnet.frame.forces`, :mod:`femnet.frame.energy`).
"""

from femnet.frame.assembly import assemble
from femnet.frame.dofs import DofMap, make_dofs
from femnet.frame.factorized import Factorization, factorize
from femnet.frame.loads import LoadCase, dipole_load, monopole_load
from femnet.frame.response import FrameModel, compile_model
from femnet.frame.solution import Solution

__all__ = ["DofMap", "make_dofs", "assemble", "LoadCase", "monopole_load", "dipole_load",
           "FrameModel", "Solution", "compile_model", "factorize", "Factorization"]
