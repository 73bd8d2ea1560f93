r"""Active loads of a :class:`~femnet.problem.model.Problem`: force pairs, cells, inclusions.

A *force pair* ``(i, j, F)`` acts on nodes ``i`` and ``j`` with equal and
opposite forces of magnitude ``|F|`` along the line between them: ``F > 0``
pulls them together (contractile, a motor or a cell pulling on two points),
``F < 0`` pushes them apart (extensile).  In the linear solve the line is
the reference one; the load keeps its nodes and magnitudes
(:class:`~femnet.frame.loads.ActiveForces`), so a nonlinear solve can make
it follow the nodes.

An *isotropic cell* (2D) at centre ``c`` with radius ``a``, ``n`` pairs,
orientation ``phi`` (degrees) and force ``F`` is ``n`` force pairs along the
diameters at ``phi + 180 k / n`` degrees, ``k = 0 .. n-1``; pair ``k`` joins
the free nodes nearest to ``c + a e_k`` and ``c - a e_k``
(``e_k = (cos, sin)`` of its angle).  Evenly spaced diameters make its first
moment isotropic for ``n >= 2`` up to where the nodes lie.

A *contracting inclusion* at centre ``c`` with radius ``a`` acts on the free
nodes ``x`` with ``|x - c| < a`` (minimum image in a periodic box): by force,
each is pulled towards ``c`` with force ``F`` (a node at ``c`` feels none),
less the mean of these forces, so the inclusion exerts no net force; or by
imposed displacement, each is moved by ``-eps (x - c)`` (an isotropic
contraction of strain ``eps``), which makes those nodes supports.  An
inclusion by force needs two nodes at least (one node's pull less the mean
is none).

Free nodes are those with no translation fixed.  The generators
(:func:`place_load`) draw every load at random from a
:class:`numpy.random.Generator`: position within a region, orientation
uniform.
"""

from dataclasses import replace

import numpy as np

from femnet.errors import FemnetError, argument_namer
from femnet.frame.loads import ActiveForces

#: the load kinds :func:`place_load` draws
KINDS = ("bond", "cross", "random", "cell", "inclusion")


def free_nodes(problem):
    """(n,) bool: nodes with no translation fixed."""
    return ~np.asarray(problem.fix, bool)[:, :problem.dim].any(axis=1)


def image(problem, d):
    """``d`` (..., dim) as minimum images in a periodic problem (else as given)."""
    if problem.box is None:
        return d
    return d - problem.box * np.round(d / problem.box)


def _nearest(problem, targets, candidates):
    """(t,) the candidate node nearest to each of ``targets`` (t, dim) (first on ties)."""
    d = image(problem, problem.points[candidates][None] - targets[:, None])
    return candidates[np.argmin((d ** 2).sum(axis=2), axis=1)]


def cell_pairs(problem):
    """``(nodes (k, 2), force (k,), cell (k,))``: the force pairs of the problem's cells.

    Raises :class:`FemnetError` naming the cell where both ends of a pair
    are one node (a radius too small for the network there) or where no
    free node exists."""
    nc = len(problem.cell_force)
    if not nc:
        return np.zeros((0, 2), np.int64), np.zeros(0), np.zeros(0, np.int64)
    free = np.nonzero(free_nodes(problem))[0]
    if not len(free):
        raise FemnetError("cells: the problem has no free node")
    cell = np.repeat(np.arange(nc), problem.cell_pairs)
    k = np.arange(len(cell)) - np.repeat(np.cumsum(problem.cell_pairs) - problem.cell_pairs,
                                         problem.cell_pairs)
    phi = np.deg2rad(problem.cell_angle[cell] + 180.0 * k / problem.cell_pairs[cell])
    e = problem.cell_radius[cell][:, None] * np.column_stack([np.cos(phi), np.sin(phi)])
    c = problem.cell_centre[cell]
    nodes = np.column_stack([_nearest(problem, c + e, free), _nearest(problem, c - e, free)])
    same = nodes[:, 0] == nodes[:, 1]
    if same.any():
        p = int(np.argmax(same))
        raise FemnetError(f"cells[{cell[p]}]: pair {k[p]}: both ends are node {nodes[p, 0]} "
                          f"(radius {problem.cell_radius[cell[p]]:g} is too small for the network "
                          "there)")
    return nodes.astype(np.int64), problem.cell_force[cell].astype(float), cell


def inclusion_nodes(problem):
    """``(nodes (p,), group (p,))``: the free nodes strictly within each inclusion's
    radius of its centre.  Raises :class:`FemnetError` naming an inclusion with none."""
    q = len(problem.inclusion_radius)
    if not q:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    free = np.nonzero(free_nodes(problem))[0]
    c = np.asarray(problem.inclusion_centre, float).reshape(q, problem.dim)
    d = image(problem, problem.points[free][None] - c[:, None])
    inside = (d ** 2).sum(axis=2) < np.asarray(problem.inclusion_radius)[:, None] ** 2
    empty = ~inside.any(axis=1)
    if empty.any():
        g = int(np.argmax(empty))
        raise FemnetError(f"inclusions[{g}]: no free node within radius "
                          f"{problem.inclusion_radius[g]:g} of its centre")
    group, idx = np.nonzero(inside)
    return free[idx].astype(np.int64), group.astype(np.int64)


def active_forces(problem):
    """:class:`~femnet.frame.loads.ActiveForces` of the problem: its pairs, its
    cells' pairs and the inclusions that pull by force."""
    cn, cf, _ = cell_pairs(problem)
    nodes, group = inclusion_nodes(problem)
    by_force = ~np.asarray(problem.inclusion_imposed, bool)
    lonely = by_force & (np.bincount(group, minlength=len(by_force)) < 2)
    if lonely.any():
        g = int(np.argmax(lonely))
        raise FemnetError(f"inclusions[{g}]: one free node within radius "
                          f"{problem.inclusion_radius[g]:g} of its centre: its pull less the mean "
                          "is no force (a larger radius, or a contraction)")
    keep = by_force[group]
    groups = np.nonzero(by_force)[0]
    renum = np.cumsum(by_force) - 1
    q = len(problem.inclusion_radius)
    return ActiveForces(
        pair_nodes=np.vstack([np.asarray(problem.pair_nodes, np.int64).reshape(-1, 2), cn]),
        pair_force=np.concatenate([np.asarray(problem.pair_force, float), cf]),
        radial_nodes=nodes[keep], radial_group=renum[group[keep]],
        radial_centre=np.asarray(problem.inclusion_centre, float).reshape(q, problem.dim)[groups],
        radial_force=np.asarray(problem.inclusion_value, float)[groups],
        box=None if problem.box is None else np.asarray(problem.box, float))


def inclusion_supports(problem):
    """``(nodes (p,), displacement (p, dim))`` imposed by the inclusions that
    contract by displacement: ``-eps (x - c)`` on their nodes."""
    nodes, group = inclusion_nodes(problem)
    imposed = np.asarray(problem.inclusion_imposed, bool)[group]
    nodes, group = nodes[imposed], group[imposed]
    q = len(problem.inclusion_radius)
    c = np.asarray(problem.inclusion_centre, float).reshape(q, problem.dim)[group]
    eps = np.asarray(problem.inclusion_value, float)[group]
    return nodes, -eps[:, None] * image(problem, problem.points[nodes] - c)


def with_inclusion_supports(problem):
    """``problem`` with its contracting inclusions that impose displacements
    replaced by those displacements as supports (itself when it has none); a
    node in two such inclusions is refused."""
    imposed = np.asarray(problem.inclusion_imposed, bool)
    if not imposed.any():
        return problem
    nodes, disp = inclusion_supports(problem)
    if len(np.unique(nodes)) < len(nodes):
        raise FemnetError("inclusions: a node lies in two inclusions that impose displacements")
    fix, pres = problem.fix.copy(), problem.prescribed.copy()
    fix[nodes, :problem.dim] = True
    pres[nodes] = disp
    keep = ~imposed
    q = len(imposed)
    return replace(problem, fix=fix, prescribed=pres,
                   inclusion_centre=np.asarray(problem.inclusion_centre).reshape(q, -1)[keep],
                   inclusion_radius=problem.inclusion_radius[keep],
                   inclusion_value=problem.inclusion_value[keep], inclusion_imposed=imposed[keep])


def check_active(problem, names=None):
    """Refuse active loads that do not define forces: pair nodes out of range or
    equal, non-finite values, cells in 3D or without pairs, radii that are not
    positive.  ``names``: what the messages call ``pair_nodes``,
    ``pair_force``, ``cell_*``, ``inclusion_*`` (:func:`~femnet.errors.argument_namer`)."""
    name = argument_namer(names)
    n = problem.n_nodes
    pn = np.asarray(problem.pair_nodes)
    if pn.ndim != 2 or pn.shape[1] != 2 or pn.dtype.kind not in "iu":
        raise FemnetError(f"{name('pair_nodes')}: expected (k, 2) node indices")
    if len(pn) and (pn.min() < 0 or pn.max() >= n):
        raise FemnetError(f"{name('pair_nodes')}: node out of range 0..{n - 1}")
    if np.any(pn[:, 0] == pn[:, 1]):
        k = int(np.argmax(pn[:, 0] == pn[:, 1]))
        raise FemnetError(f"{name('pair_nodes')}[{k}]: both ends are node {pn[k, 0]}")
    if len(problem.cell_force) and problem.dim != 2:
        raise FemnetError(f"{name('cell_centre')}: cells are 2D loads")
    for key, positive in (("pair_force", False), ("cell_radius", True), ("cell_angle", False),
                          ("cell_force", False), ("inclusion_radius", True),
                          ("inclusion_value", False), ("cell_centre", False),
                          ("inclusion_centre", False)):
        v = np.asarray(getattr(problem, key), float)
        if not np.all(np.isfinite(v)) or (positive and np.any(v <= 0)):
            raise FemnetError(f"{name(key)}: expected finite{' positive' if positive else ''} "
                              "numbers")
    if np.any(np.asarray(problem.cell_pairs) < 1):
        raise FemnetError(f"{name('cell_pairs')}: a cell needs at least one pair")


def add_pairs(problem, nodes, force):
    """A copy of ``problem`` with force pairs ``nodes`` (k, 2) of ``force``
    (scalar or (k,); > 0 contractile) added."""
    nodes = np.asarray(nodes, np.int64).reshape(-1, 2)
    force = np.broadcast_to(np.asarray(force, float), (len(nodes),))
    out = replace(problem, pair_nodes=np.vstack([problem.pair_nodes, nodes]),
                  pair_force=np.concatenate([problem.pair_force, force]))
    check_active(out, {"pair_nodes": "nodes", "pair_force": "force"})
    return out


def add_cell(problem, centre, radius, pairs=6, angle=0.0, force=1.0):
    """A copy of ``problem`` with an isotropic cell added (2D): ``pairs`` force
    pairs of ``force`` (> 0 contractile) along diameters of ``radius`` about
    ``centre``, the first at ``angle`` degrees."""
    out = replace(problem, cell_centre=np.vstack([problem.cell_centre.reshape(-1, 2),
                                                  np.asarray(centre, float).reshape(1, -1)]),
                  cell_radius=np.append(problem.cell_radius, float(radius)),
                  cell_angle=np.append(problem.cell_angle, float(angle)),
                  cell_force=np.append(problem.cell_force, float(force)),
                  cell_pairs=np.append(problem.cell_pairs, int(pairs)).astype(np.int64))
    check_active(out, {"cell_centre": "centre", "cell_radius": "radius", "cell_angle": "angle",
                       "cell_force": "force", "cell_pairs": "pairs"})
    return out


def add_inclusion(problem, centre, radius, force=None, contraction=None):
    """A copy of ``problem`` with a contracting inclusion added: give ``force``
    (each free node within ``radius`` of ``centre`` pulled towards it, > 0
    inwards) or ``contraction`` (the strain ``eps`` of the imposed
    displacement ``-eps (x - centre)``)."""
    if (force is None) == (contraction is None):
        raise FemnetError("give exactly one of force and contraction")
    q = len(problem.inclusion_radius)
    out = replace(
        problem,
        inclusion_centre=np.vstack([np.asarray(problem.inclusion_centre, float).reshape(q, problem.dim),
                                    np.asarray(centre, float).reshape(1, problem.dim)]),
        inclusion_radius=np.append(problem.inclusion_radius, float(radius)),
        inclusion_value=np.append(problem.inclusion_value,
                                  float(force if contraction is None else contraction)),
        inclusion_imposed=np.append(problem.inclusion_imposed, contraction is not None))
    check_active(out, {"inclusion_centre": "centre", "inclusion_radius": "radius",
                       "inclusion_value": "force" if contraction is None else "contraction"})
    return out


def fibre_chords(problem, span):
    """``(a (c,), b (c,), chord (c, dim))``: the end nodes and chord vectors (from ``a``
    to ``b``, images included) of every run of ``span`` consecutive segments of one
    fibre whose ends are two nodes."""
    seg, fil = problem.segments, problem.filament
    first = np.arange(max(len(seg) - span + 1, 0))
    first = first[fil[first] == fil[first + span - 1]]
    v = problem.segment_vectors()
    cum = np.cumsum(v, axis=0)
    a, b = seg[first, 0], seg[first + span - 1, 1]
    chord = cum[first + span - 1] - cum[first] + v[first]
    keep = a != b                                   # a closed fibre's full turn
    return a[keep], b[keep], chord[keep]


def _in_region(problem, x, centre, radius):
    """(k,) bool: points ``x`` within ``radius`` of ``centre`` (None: everywhere)."""
    if radius is None:
        return np.ones(len(x), bool)
    return (image(problem, x - centre) ** 2).sum(axis=1) < radius ** 2


def _draw_point(problem, rng, centre, radius):
    """A point uniform in the disc ``radius`` about ``centre``, or in the box (None)."""
    if radius is None:
        return rng.random(problem.dim) * problem.box
    r, t = radius * np.sqrt(rng.random()), 2 * np.pi * rng.random()
    return np.asarray(centre, float) + r * np.array([np.cos(t), np.sin(t)])


def place_load(problem, kind, rng, force=1.0, centre=(0.0, 0.0), region=None, span=2,
               length=None, pairs=6, radius=None):
    """A random active load of ``kind`` (:data:`KINDS`) added to ``problem``.

    Returns ``(problem with the load, its centre (dim,))``.

    Parameters
    ----------
    kind : ``"bond"`` a pair on the two ends of one segment whose ends are
        free; ``"cross"`` a pair on the ends of ``span`` consecutive segments
        of one fibre (across ``span - 1`` crosslinks); ``"random"`` a pair
        from a free node to the free node nearest the point ``length`` from
        it in a uniform direction; ``"cell"`` an isotropic cell of ``pairs``
        pairs and ``radius``, orientation uniform; ``"inclusion"`` an
        inclusion of ``radius`` pulling by ``force``, its centre redrawn
        while fewer than two free nodes lie within ``radius`` (a pore of
        the network).
    rng : numpy.random.Generator
    force : the pair (cell, inclusion) force, > 0 contractile
    centre, region : loads are placed with their centre (bonds: the midpoint,
        pairs: the nodes) within ``region`` of ``centre``; None: anywhere
        (a periodic box)
    span, length, pairs, radius : as above (``length``, ``radius`` needed
        for their kinds)

    The centre of a pair is its midpoint; the draws use ``rng`` in a fixed
    order per kind.  Raises :class:`FemnetError` where no candidate exists.
    """
    if kind not in KINDS:
        raise FemnetError(f"unknown load kind {kind!r} (choose from {', '.join(KINDS)})")
    free = free_nodes(problem)
    x = problem.points
    centre = np.asarray(centre, float)
    if kind in ("bond", "cross"):
        k = 1 if kind == "bond" else int(span)
        if k < 1:
            raise FemnetError(f"span must be >= 1 (got {span})")
        a, b, chord = fibre_chords(problem, k)
        mid = x[a] + 0.5 * chord
        ok = free[a] & free[b] & _in_region(problem, mid, centre, region)
        if not ok.any():
            raise FemnetError(f"no {kind} pair with free ends within {region} of the centre")
        s = rng.choice(np.nonzero(ok)[0])
        return add_pairs(problem, [[a[s], b[s]]], force), mid[s]
    if kind == "random":
        if length is None or not length > 0:
            raise FemnetError("a random pair needs a positive length")
        cand = np.nonzero(free & _in_region(problem, x, centre, region))[0]
        if not len(cand):
            raise FemnetError(f"no free node within {region} of the centre")
        i = rng.choice(cand)
        t = 2 * np.pi * rng.random()
        others = np.nonzero(free & (np.arange(len(x)) != i))[0]
        j = _nearest(problem, (x[i] + length * np.array([np.cos(t), np.sin(t)]))[None], others)[0]
        return add_pairs(problem, [[i, j]], force), x[i] + 0.5 * image(problem, x[j] - x[i])
    if radius is None or not radius > 0:
        raise FemnetError(f"a {kind} needs a positive radius")
    c = _draw_point(problem, rng, centre, region)
    if kind == "cell":
        angle = 180.0 / int(pairs) * rng.random()
        return add_cell(problem, c, radius, pairs, angle, force), c
    for _ in range(MAX_DRAWS):            # a pore of the network may hold no node, or one
        if _in_region(problem, x[free], c, radius).sum() >= 2:
            return add_inclusion(problem, c, radius, force=force), c
        c = _draw_point(problem, rng, centre, region)
    raise FemnetError(f"fewer than two free nodes within {radius:g} of each of {MAX_DRAWS} "
                      "inclusion centres drawn")


#: centres an inclusion draws until one has two free nodes within its radius
MAX_DRAWS = 100
