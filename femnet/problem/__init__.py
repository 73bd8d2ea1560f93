"""Any 2D or 3D fibre network as a frame problem: the data model, files, solve.

>>> import femnet
>>> prob = femnet.Problem.read("cantilever.json")        # doctest: +SKIP
>>> sol = femnet.solve(prob)                              # doctest: +SKIP
>>> sol.displacement, sol.axial_force, sol.reaction       # doctest: +SKIP
"""

from femnet.problem.model import Problem
from femnet.problem.linear import solve

__all__ = ["Problem", "solve"]
