"""networkx import and export (optional extra ``networkx``).

Nodes carry ``pos`` = (x, y).  Export: one edge per segment with attributes
``fibre``, ``mu``, ``kappa`` (and, when periodic, ``shift``: the image of
the other end seen from the ``tail`` node; the graph's ``box``).  Import: if every edge has a ``fibre`` attribute, the edges of a
fibre are chained into that fibre (in path order); otherwise every edge is
its own straight fibre, so each node of degree >= 2 is a crosslink (the
usual picture of lattice, Voronoi or image-skeleton graphs).  Moduli come
from edge attributes ``mu``/``kappa`` or the defaults given.
"""

import numpy as np

from femnet.errors import FemnetError
from femnet.problem.model import Problem


def _nx():
    try:
        import networkx
    except ImportError:
        raise FemnetError("networkx is not installed: pip install 'femnet[networkx]'") from None
    return networkx


def to_networkx(problem):
    """A ``networkx.MultiGraph`` of ``problem`` (segments as edges)."""
    nx = _nx()
    g = nx.MultiGraph(box=None if problem.box is None else problem.box.tolist())
    g.add_nodes_from((i, {"pos": tuple(p)}) for i, p in enumerate(problem.points.tolist()))
    mu, kappa = problem.mu, problem.kappa
    for s, (a, b) in enumerate(problem.segments.tolist()):
        attr = {"fibre": int(problem.filament[s]), "mu": float(mu[s]), "kappa": float(kappa[s])}
        if problem.box is not None:   # the image of b seen from a ("tail")
            attr["shift"] = tuple(int(v) for v in problem.shift[s])
            attr["tail"] = a
        g.add_edge(a, b, **attr)
    return g


def from_networkx(g, mu=1.0, kappa=None, joint="hinged", k_theta=0.0):
    """A :class:`Problem` from a graph with ``pos`` on every node."""
    _nx()
    nodes = list(g.nodes)
    index = {v: i for i, v in enumerate(nodes)}
    try:
        points = np.array([g.nodes[v]["pos"][:2] for v in nodes], float)
    except (KeyError, TypeError, IndexError, ValueError):
        raise FemnetError("every graph node needs a 'pos' attribute (x, y) of real numbers") from None
    if points.ndim != 2 or points.shape[1] != 2 or not np.isfinite(points).all():
        bad = 0 if points.ndim != 2 or points.shape[1] != 2 else int(np.argmin(np.isfinite(points).all(1)))
        raise FemnetError(f"graph node {nodes[bad]!r}: 'pos' must be two finite numbers")
    edges = list(g.edges(data=True))
    if not edges:
        raise FemnetError("graph has no edges")
    if kappa is None and not all("kappa" in d for _, _, d in edges):
        raise FemnetError("give kappa (or a 'kappa' attribute on every edge)")
    box = g.graph.get("box")
    edges = [(a, b, _oriented(a, d)) for a, b, d in edges]
    chains, mus, kappas, shifts = [], [], [], []
    if all("fibre" in d for _, _, d in edges):
        by_fibre = {}
        for a, b, d in edges:
            by_fibre.setdefault(d["fibre"], []).append((index[a], index[b], d))
        for f, es in by_fibre.items():
            chain, sh = _chain(es, f)
            chains.append(chain)
            shifts.append(sh)
            mus.append(es[0][2].get("mu", mu))
            kappas.append(es[0][2].get("kappa", kappa))
    else:
        for a, b, d in edges:
            chains.append([index[a], index[b]])
            shifts.append([list(d.get("shift", (0, 0)))])
            mus.append(d.get("mu", mu))
            kappas.append(d.get("kappa", kappa))
    flat_shifts = [v for sh in shifts for pair in sh for v in pair]
    if (any(type(v) is bool for v in (*mus, *kappas))
            or not all(isinstance(v, (int, np.integer)) and type(v) is not bool for v in flat_shifts)):
        raise FemnetError("graph: 'mu' and 'kappa' must be numbers (not booleans), "
                          "'shift' pairs of integers")
    try:
        mus, kappas = np.array(mus, float), np.array(kappas, float)
        box = None if box is None else np.array(box, float)
        shifts = [np.array(s, np.int64) for s in shifts]
    except (TypeError, ValueError, OverflowError):
        raise FemnetError("graph: 'mu', 'kappa' and 'box' must be numbers, 'shift' integer pairs") from None
    for name, v in (("mu", mus), ("kappa", kappas), ("box", box if box is not None else np.ones(1))):
        if not np.all(np.isfinite(v) & (v > 0)):
            raise FemnetError(f"graph: every '{name}' must be a positive finite number")
    p = Problem.from_fibres(points, chains, mu=mus, kappa=kappas, box=box,
                            shifts=shifts if box is not None else None, joint=joint, k_theta=k_theta)
    zero = p.segment_lengths() <= 0
    if zero.any():
        a, b = p.segments[np.argmax(zero)]
        raise FemnetError(f"graph edge {nodes[a]!r} - {nodes[b]!r} has zero length "
                          f"(a self-loop or two nodes at one position)")
    return p


def _oriented(a, d):
    """Edge data with ``shift`` seen from ``a`` (undirected graphs may report
    an edge either way round; ``tail`` says which end the shift is from)."""
    if "shift" in d and d.get("tail", a) != a:
        d = dict(d, shift=tuple(-v for v in d["shift"]), tail=a)
    return d


def _chain(edges, f):
    """Order the edges of one fibre into a path (or a cycle, a closed fibre)."""
    adj = {}
    for k, (a, b, d) in enumerate(edges):
        sx, sy = d.get("shift", (0, 0))
        adj.setdefault(a, []).append((k, b, [sx, sy]))
        adj.setdefault(b, []).append((k, a, [-sx, -sy]))
    ends = [v for v, ns in adj.items() if len(ns) == 1]
    if any(len(ns) > 2 for ns in adj.values()) or len(ends) not in (0, 2):
        raise FemnetError(f"graph fibre {f!r}: its edges do not form one path")
    chain, shifts, used = [ends[0] if ends else edges[0][0]], [], set()
    while len(used) < len(edges):
        nxt = [(k, v, s) for k, v, s in adj[chain[-1]] if k not in used]
        if not nxt:
            raise FemnetError(f"graph fibre {f!r}: its edges do not form one path")
        k, v, s = nxt[0]
        used.add(k)
        chain.append(v)
        shifts.append(s)
    return chain, shifts
