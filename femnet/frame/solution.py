"""The one result type of every linear solve, :class:`Solution`, its field table, and how a column of unknowns becomes one.

:data:`FIELDS` lists every array a solution can hold: where it lives (on
the nodes, the segments or the pairs of fibres on rotational springs), its
unit and its shape per item in each dimension (absent: the field does not
exist in that dimension).  Unit scaling and contraction of problems
(:mod:`femnet.problem.linear`), solution files (:mod:`femnet.io.npz`) and
VTU files (:mod:`femnet.io.vtu`) loop over it: a new field is one row here.
"""

from dataclasses import dataclass

import numpy as np

from femnet.frame.energy import midpoint_displacement, nodal_displacement
from femnet.frame.forces import frame_results


@dataclass(frozen=True)
class Field:
    """One solution array.

    ``on``: ``node`` (n rows), ``segment`` (m) or ``pair`` (p: pairs of
    fibres on rotational springs); ``unit``: ``length``, ``angle``,
    ``force``, ``moment`` (force x length) or ``energy`` (force x
    displacement); ``vtu``: written to VTU files (point or cell data);
    ``shapes``: dimension -> shape of one item (``()`` a scalar; a
    dimension absent: no such field there); ``members``: filled by the
    member-force post-processing (:func:`~femnet.frame.forces.frame_results`);
    ``fill``: a contracted segment's value (its member forces are NaN, its
    energies 0); ``merged``: how a node field of merged nodes maps back,
    ``share`` (every original node the merged value) or ``first`` (forces:
    on the first original node, 0 on the others, sums kept); ``stored``:
    False for what is derived from the load (``applied_force``)."""

    name: str
    on: str
    unit: str
    shapes: dict
    members: bool = True
    fill: float = np.nan
    merged: str = "first"
    stored: bool = True
    vtu: bool = True

    def shape(self, dim, n, m, p):
        """The array's shape for ``n`` nodes, ``m`` segments and ``p`` spring
        pairs in ``dim`` dimensions, or None where it has no such field."""
        if dim not in self.shapes:
            return None
        return ({"node": n, "segment": m, "pair": p}[self.on],) + self.shapes[dim]


_D = {2: (2,), 3: (3,)}
_S = {2: (), 3: ()}
#: every solution array, in the order of the files (module docstring)
FIELDS = (
    Field("displacement", "node", "length", _D, members=False, merged="share"),
    Field("applied_force", "node", "force", _D, members=False, stored=False),
    Field("reaction", "node", "force", _D),
    Field("reaction_moment", "node", "moment", {2: (), 3: (3,)}, vtu=False),
    Field("axial_force", "segment", "force", _S),
    Field("shear_force", "segment", "force", {2: ()}),
    Field("moment", "segment", "moment", {2: (2,)}),
    Field("torque", "segment", "moment", {3: ()}),
    Field("end_force", "segment", "force", {3: (2, 3)}),
    Field("end_moment", "segment", "moment", {3: (2, 3)}),
    Field("rotation", "segment", "angle", {2: (2,), 3: (2, 3)}),
    Field("stretch_energy", "segment", "energy", _S, fill=0.0),
    Field("bend_energy", "segment", "energy", _S, fill=0.0),
    Field("twist_energy", "segment", "energy", {3: ()}, fill=0.0),
    Field("spring_energy", "pair", "energy", _S),
    Field("midpoint_displacement", "segment", "length", _D, members=False, vtu=False),
)
#: the fields by name
FIELD = {f.name: f for f in FIELDS}
#: the fields a solution stores (all but those derived from its load)
STORED = tuple(f.name for f in FIELDS if f.stored)


def fields_of(dim):
    """The :data:`FIELDS` that exist in ``dim`` dimensions."""
    return tuple(f for f in FIELDS if dim in f.shapes)


class Solution:
    """One load case solved on one model: the result of every linear solve.

    The arrays of :data:`FIELDS` are attributes (conventions of
    :mod:`femnet.frame.forces`; n nodes, m segments, p spring pairs):
    ``displacement`` (n, dim) total node translations (prescribed values at
    supported nodes); energies per segment and spring pair; with
    ``members`` rotations, member forces, reactions and exact midpoint
    displacements (:func:`~femnet.frame.energy.midpoint_displacement`);
    ``applied_force`` (n, dim) the nodal forces of the load (a dipole
    applies none).  ``results`` holds the fields computed, and only those
    of the model's dimension (a field of the other dimension, or one not
    computed, reads None).

    ``x`` (n_dof,) the unknowns, ``model`` the compiled model, ``load`` the
    :class:`~femnet.frame.loads.LoadCase`, ``info`` the solver's
    :class:`~femnet.solvers.base.SolveInfo`, ``notes`` what femnet did to the
    problem on the way (counter-forces, contracted segments, ...), ``source``
    the network or problem as the user gave it (None: ``model.geometry``; a
    problem solved in its own units or with contracted segments is compiled
    from a transformed copy, and the solution is mapped back to ``source``),
    ``status`` ``ok`` or ``unstable`` (a nonlinear state that is not a minimum).
    """

    def __init__(self, model, load, x, info, displacement, notes=None, source=None, status="ok",
                 **results):
        unknown = sorted(set(results) - set(STORED))
        if unknown:
            raise TypeError(f"Solution: no field {unknown[0]!r} (fields: {', '.join(STORED)})")
        self.model, self.load, self.x, self.info = model, load, x, info
        self.notes = [] if notes is None else notes
        self.source, self.status = source, status
        self.results = {}
        if displacement is not None:
            self.displacement = displacement
        for k, v in results.items():
            setattr(self, k, v)

    def __getattr__(self, name):            # a field not computed, or of the other dimension
        if name in STORED:
            return self.__dict__.get("results", {}).get(name)
        raise AttributeError(f"'Solution' object has no attribute {name!r}")

    def __setattr__(self, name, value):
        if name in STORED:
            if value is None:
                self.results.pop(name, None)
            else:
                self.results[name] = value
        else:
            object.__setattr__(self, name, value)

    def replace(self, **changes):
        """A copy with ``changes`` (fields or the other attributes)."""
        out = Solution(self.model, self.load, self.x, self.info, None, list(self.notes),
                       self.source, self.status)
        out.results = dict(self.results)
        for k, v in changes.items():
            setattr(out, k, v)
        return out

    def __repr__(self):
        return f"Solution({self.load.name}, fields {', '.join(self.results)})"

    @property
    def geometry(self):
        """The network or problem as given (``source``), else the compiled one."""
        return self.model.geometry if self.source is None else self.source

    @property
    def dofs(self):
        return self.model.dofs

    @property
    def system(self):
        return self.model.system

    @property
    def applied_force(self):
        return self.load.force

    @property
    def energy(self):
        e = float(self.stretch_energy.sum() + self.bend_energy.sum())
        for part in (self.twist_energy, self.spring_energy):
            e += float(part.sum()) if part is not None else 0.0
        return e

    @property
    def residual(self):
        return float(np.max(self.info.residual))


def solution(model, load, x, info, members=False):
    """The :class:`Solution` of ``load`` on the compiled ``model`` from the unknowns
    ``x``: displacements, and with ``members`` the member fields of
    :data:`FIELDS` and midpoint displacements (energies alone are set by
    :meth:`~femnet.frame.factorized.Factorization.solutions`, for every column at once)."""
    geo, dofs, system = model.geometry, model.dofs, model.system
    u = nodal_displacement(geo, dofs, x)
    if load.prescribed is not None:
        u = np.where(np.asarray(geo.fix, bool)[:, :dofs.dim], load.prescribed, u)
    sol = Solution(model, load, x, info, u)
    if members:
        res = frame_results(geo, dofs, system, x, load.imposed, load.force, load.moment)
        for f in fields_of(dofs.dim):
            if f.members:
                setattr(sol, f.name, res[f.name])
        sol.midpoint_displacement = midpoint_displacement(geo, dofs, x, load, system,
                                                          res["d"])[:geo.n_segments]
    return sol
