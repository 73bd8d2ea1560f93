"""Graph steps shared by the frame, the generators and the problems: components,
their representative nodes, contraction of segments, dangling ends.

Array layouts: a graph has ``n`` nodes ``0 .. n-1`` and edges ``a[i] - b[i]``
(two (k,) integer arrays, undirected; a segment table ``segments`` (m, 2) gives
them as ``*segments.T``).  Components are labelled ``0 .. n_comp-1`` by
:func:`scipy.sparse.csgraph.connected_components`; the *representative* of a
component is its smallest node index.
"""

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components


def component_labels(n, a, b):
    """(n,) connected-component label of every node of the graph with edges ``a[i] - b[i]``."""
    g = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    return connected_components(g, directed=False)[1]


def representatives(labels):
    """(n_comp,) smallest node index of each component, from the (n,) ``labels``
    ``0 .. n_comp-1`` of every node (e.g. :func:`component_labels`, or any map
    of nodes onto merged nodes that hits every merged node)."""
    labels = np.asarray(labels)
    first = np.full(int(labels.max()) + 1 if len(labels) else 0, len(labels))
    np.minimum.at(first, labels, np.arange(len(labels)))
    return first


def component_roots(n, a, b):
    """(n_comp,) smallest node of every connected component of the graph with
    edges ``a[i] - b[i]`` (nodes on no edge are components of their own)."""
    return representatives(component_labels(n, a, b))


def merged_nodes(n, a, b):
    """(n,) representative of every node when the edges ``a[i] - b[i]`` are
    contracted: the smallest node index of its component (nodes on no edge map
    to themselves)."""
    labels = component_labels(n, a, b)
    return representatives(labels)[labels]


def contract_segments(n, segments, short):
    """Contract the ``short`` (m,) bool segments of ``segments`` (m, 2) to points.

    Returns ``(rep, merged, kept)``: ``rep`` (n,) the representative node of
    every node (:func:`merged_nodes` over the short segments), ``merged``
    (m, 2) the segments on representatives, ``kept`` (m,) bool the segments
    that still join two nodes (the short ones and any that collapsed with them
    are dropped).
    """
    rep = merged_nodes(n, *segments[short].T)
    merged = rep[segments]
    return rep, merged, merged[:, 0] != merged[:, 1]


def strip_dangling(n, a, b, keep):
    """``keep`` (k,) bool less the edges with an end on no other kept edge,
    repeatedly (dangling ends pruned to the last node of degree 2 or more);
    a new array."""
    keep = np.array(keep, bool)
    while True:
        deg = np.bincount(np.concatenate([a[keep], b[keep]]), minlength=n)
        dead = keep & ((deg[a] < 2) | (deg[b] < 2))
        if not dead.any():
            return keep
        keep &= ~dead
