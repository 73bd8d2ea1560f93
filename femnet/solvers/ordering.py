"""Fill-reducing orderings from the network: nested dissection of the node graph.

The frame's stiffness couples the dofs of a crosslink node (two translations,
one rotation per filament through it) with those of its neighbours along the
filaments: its graph is the crosslink graph with every vertex blown up into a
small clique.  The crosslink graph of these networks is nearly planar
(filaments cross only at crosslinks), the case where nested dissection beats
minimum degree: on the R = 5 L reference network METIS nested dissection
cuts the factor's flops 4.0x against CHOLMOD's AMD (docs/performance.md).

:func:`dof_permutation` compresses the dofs into nodes (the dofs that share a
position, from ``coords``), orders the node graph, ~4x smaller than the dof
graph, with METIS (``pymetis.nested_dissection``, each node weighted by its
number of dofs) and expands the order to dofs: each node's dofs stay
together, in their original order.

Orderings are named ``amd`` (CHOLMOD's approximate minimum degree),
``nd`` (this nested dissection) and ``auto`` (``nd`` from
:data:`AUTO_MIN_DOFS` dofs on, where it measured faster, else ``amd``).
A matrix without coordinates is always ordered by AMD.
"""

from functools import lru_cache

import numpy as np

from femnet.errors import FemnetError

ORDERINGS = ("auto", "amd", "nd")
#: ``auto`` uses nested dissection from this many dofs on (docs/performance.md)
AUTO_MIN_DOFS = 5000


def resolve_ordering(name, n_dof, coords):
    """The ordering to use, ``"amd"`` or ``"nd"``, for a system of ``n_dof``
    dofs; ``coords`` None (positions unknown) gives ``"amd"``."""
    if name not in ORDERINGS:
        raise FemnetError(f"unknown ordering {name!r} (choose {', '.join(ORDERINGS)})")
    if coords is None:
        return "amd"
    if name == "auto":
        return "nd" if n_dof >= AUTO_MIN_DOFS else "amd"
    return name


def node_graph(coords, u, v):
    """Compress dofs into nodes; the node graph in CSR form.

    Parameters
    ----------
    coords : (n_dof, dim) position of the node each dof belongs to (dim 2 or 3)
    u, v : int arrays of dof pairs that are coupled (any order, duplicates allowed)

    Returns
    -------
    node : (n_dof,) node of each dof
    indptr, indices : symmetric node adjacency without self-loops or duplicates
    """
    import scipy.sparse as sp
    # group equal positions by a hash of their bits (an integer sort, 2.4x faster
    # than sorting the positions); a collision would merge two nodes of the
    # graph, which changes the fill, never the solution
    bits = np.ascontiguousarray(coords, dtype=float).view(np.uint64)
    key = bits[:, 0].copy()
    for col, mix in zip(bits.T[1:], (0x9E3779B97F4A7C15, 0xC2B2AE3D27D4EB4F)):
        key ^= col * np.uint64(mix)             # every coordinate: 3D nodes differ in z too
    _, node = np.unique(key, return_inverse=True)
    node = node.ravel()
    n = int(node.max()) + 1 if len(node) else 0
    a, b = node[u], node[v]
    keep = a != b
    a, b = a[keep], b[keep]
    G = sp.csr_matrix((np.ones(2 * len(a), np.int8), (np.concatenate([a, b]),
                                                       np.concatenate([b, a]))), shape=(n, n))
    return node, G.indptr, G.indices


def dof_permutation(coords, u, v):
    """Nested-dissection permutation of the dofs: ``perm[k]`` is eliminated k-th.

    ``coords`` (n_dof, 2) node position of each dof, ``u, v`` coupled dof pairs
    (the matrix pattern, or one pair per element end).  METIS orders the node
    graph with every node weighted by its dof count; dofs of one node stay
    contiguous and in their original order.
    """
    node, indptr, indices = node_graph(coords, u, v)
    weight = np.bincount(node)
    order = metis_nested_dissection(indptr, indices, weight)
    rank = np.empty(len(weight), np.int64)
    rank[order] = np.arange(len(weight))
    return np.argsort(rank[node], kind="stable")


def metis_nested_dissection(indptr, indices, weight):
    """METIS ``NodeND`` order of the graph ``(indptr, indices)`` (CSR, symmetric,
    no self-loops) with vertex weights ``weight``: ``order[k]`` is eliminated
    k-th.

    Called through ctypes on the ``METIS_NodeND`` that pymetis's extension
    exports, so that METIS runs without the GIL (the solver overlaps it with
    building the matrix, :mod:`femnet.solvers.direct`); the same call as
    ``pymetis.nested_dissection`` with METIS's default options, which is
    used where the symbol is not exported.
    """
    import pymetis
    idx = pymetis.zero_copy_dtype()          # METIS's integer
    xadj, adjncy, vwgt = (np.ascontiguousarray(a, dtype=idx) for a in (indptr, indices, weight))
    nd = _metis_node_nd()
    if nd is None:
        order, _ = pymetis.nested_dissection(pymetis.CSRAdjacency(xadj, adjncy), vweights=vwgt)
        return np.asarray(order)
    n = np.array([len(vwgt)], idx)
    options = np.full(METIS_NOPTIONS, -1, idx)     # -1: METIS's default for every option
    perm, iperm = np.empty(len(vwgt), idx), np.empty(len(vwgt), idx)
    status = nd(*(a.ctypes.data for a in (n, xadj, adjncy, vwgt, options, perm, iperm)))
    if status != METIS_OK:
        raise FemnetError(f"METIS_NodeND failed (status {status})")
    return perm


#: METIS 5 ``METIS_NOPTIONS`` and ``METIS_OK`` (metis.h)
METIS_NOPTIONS, METIS_OK = 40, 1


@lru_cache(maxsize=1)
def _metis_node_nd():
    """``METIS_NodeND`` of pymetis's extension, or None where it is not exported."""
    import ctypes

    import pymetis._internal as ext
    try:
        fn = ctypes.CDLL(ext.__file__).METIS_NodeND
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_void_p] * 7
    fn.restype = ctypes.c_int
    return fn
