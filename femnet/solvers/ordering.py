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

:func:`node_amd_permutation` orders the same node graph by approximate
minimum degree instead (SuiteSparse's ``amd_order``, from the ``libamd``
that cvxopt's CHOLMOD links), unweighted: at ensemble sizes (R = L, ~8k
dofs) it costs ~1 ms against METIS's ~5 ms and gives a factor as small
(about the flops of nested dissection up to ~30k dofs, 1.5x them at
130k-200k, and 40 % of those of CHOLMOD's own AMD on the dof graph).  The
whole solve measured faster than with nested dissection up to R = 4 L
(128k dofs) and level with it at R = 5 L (docs/performance.md).

Orderings are named ``amd`` (CHOLMOD's approximate minimum degree of the
dof graph), ``node-amd`` (AMD of the node graph), ``nd`` (nested dissection
of the node graph) and ``auto``: ``amd`` below :data:`AUTO_MIN_DOFS` dofs,
``node-amd`` below :data:`AUTO_ND_MIN_DOFS`, ``nd`` from there on (where
METIS's better separators pay for its time; docs/performance.md); in 3D
(``coords`` with three columns) ``auto`` is ``amd`` at every size: on welded
simple-cubic lattices ``node-amd`` took 1.9x the time and 1.5x the memory
of AMD at 24 573 dofs and ``nd`` was no faster than AMD up to 83k dofs
(3.2x slower there; docs/3d.md, "Speed and scale"), and from
:data:`AUTO_3D_CHEAPER_MIN_DOFS` dofs on ``cheaper``: both CHOLMOD's AMD and
nested dissection are analysed (CHOLMOD's symbolic analysis, no factor) and
the one of fewer flops is factored (random rods: nested dissection, 3x fewer
flops and 1.7x less fill at 1.6e5 dofs, 6x and 2.5x at 3.9e5).  A matrix
without coordinates is always ordered by AMD; ``node-amd`` falls back to
``nd`` where ``amd_order`` cannot be found.
"""

from functools import lru_cache

import numpy as np

from femnet.errors import FemnetError

ORDERINGS = ("auto", "amd", "node-amd", "nd", "cheaper")
#: 3D: ``auto`` is ``cheaper`` (AMD or ``nd``, whichever CHOLMOD's analysis gives fewer flops)
#: from this many dofs on (docs/3d.md, "Speed and scale")
AUTO_3D_CHEAPER_MIN_DOFS = 100000
#: ``auto`` orders the node graph (``node-amd``) from this many dofs on (docs/performance.md)
AUTO_MIN_DOFS = 5000
#: ``auto`` uses nested dissection from this many dofs on (docs/performance.md)
AUTO_ND_MIN_DOFS = 150000


def resolve_ordering(name, n_dof, coords):
    """The ordering to use, ``"amd"``, ``"node-amd"``, ``"nd"`` or (3D
    ``auto`` from :data:`AUTO_3D_CHEAPER_MIN_DOFS` dofs) ``"cheaper"``, for
    a system of ``n_dof`` dofs; ``coords`` None (positions unknown) gives ``"amd"``."""
    if name not in ORDERINGS:
        raise FemnetError(f"unknown ordering {name!r} (choose {', '.join(ORDERINGS)})")
    if coords is None:
        return "amd"
    if name == "auto" and np.shape(coords)[1] == 3:
        # 3D: CHOLMOD's own AMD beat the node orderings on small lattices; above, the cheaper
        return "amd" if n_dof < AUTO_3D_CHEAPER_MIN_DOFS else "cheaper"
    if name == "auto":
        name = "amd" if n_dof < AUTO_MIN_DOFS else "node-amd" if n_dof < AUTO_ND_MIN_DOFS else "nd"
    if name == "node-amd" and not node_amd_available():
        return "nd"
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
    # group equal positions by a hash of their bits (an integer sort, 2.4x faster
    # than sorting the positions); a collision would merge two nodes of the
    # graph, which changes the fill, never the solution
    bits = np.ascontiguousarray(coords, dtype=float).view(np.uint64)
    key = bits[:, 0].copy()
    for col, mix in zip(bits.T[1:], (0x9E3779B97F4A7C15, 0xC2B2AE3D27D4EB4F)):
        key ^= col * np.uint64(mix)             # every coordinate: 3D nodes differ in z too
    _, node = np.unique(key, return_inverse=True)
    node = node.ravel()
    return node, *node_adjacency(node, u, v)


def node_adjacency(node, u, v):
    """``(indptr, indices)``: the symmetric adjacency (CSR, no self-loops or
    duplicates) of the nodes ``node`` (n_dof,) (numbered from 0) that the
    coupled dof pairs ``u, v`` join."""
    import scipy.sparse as sp
    n = int(node.max()) + 1 if len(node) else 0
    a, b = node[u], node[v]
    keep = a != b
    a, b = a[keep], b[keep]
    G = sp.csr_matrix((np.ones(2 * len(a), np.int8), (np.concatenate([a, b]),
                                                       np.concatenate([b, a]))), shape=(n, n))
    return G.indptr, G.indices


def ordering_permutation(name, coords, u, v):
    """The dof permutation of the node-graph ordering ``name`` (``"nd"``:
    :func:`dof_permutation`, ``"node-amd"``: :func:`node_amd_permutation`)."""
    return (node_amd_permutation if name == "node-amd" else dof_permutation)(coords, u, v)


def _expand(node, order):
    """Dof permutation from the node order ``order``: each node's dofs together,
    in their original order."""
    # 16-bit ranks where they fit: numpy's stable sort is then a radix sort
    rank = np.empty(len(order), np.uint16 if len(order) <= 2 ** 16 else np.int64)
    rank[order] = np.arange(len(order))
    return np.argsort(rank[node], kind="stable")


def node_amd_permutation(coords, u, v):
    """Approximate-minimum-degree permutation of the dofs from the node graph
    (as :func:`dof_permutation`, with ``amd_order``'s default controls in
    place of METIS; node weights are not used)."""
    node, indptr, indices = node_graph(coords, u, v)
    return _expand(node, amd_order(indptr, indices))


def node_amd_available():
    """Whether :func:`node_amd_permutation` can run here (``libamd`` found)."""
    return _amd_order() is not None


def node_amd_of_nodes(node, u, v):
    """:func:`node_amd_permutation` for dofs whose nodes ``node`` (n_dof,) are known
    (numbered from 0) instead of their positions."""
    return _expand(node, amd_order(*node_adjacency(node, u, v)))


def amd_order(indptr, indices):
    """SuiteSparse ``amd_order`` of the symmetric pattern ``(indptr, indices)``
    (CSR, sorted, no duplicates; the diagonal may be absent): ``order[k]`` is
    eliminated k-th."""
    fn = _amd_order()
    n = len(indptr) - 1
    ap, ai = (np.ascontiguousarray(a, dtype=np.int32) for a in (indptr, indices))
    order = np.empty(n, np.int32)
    status = fn(n, ap.ctypes.data, ai.ctypes.data, order.ctypes.data, None, None)
    if status < 0:                       # AMD_OK 0, AMD_OK_BUT_JUMBLED 1
        raise FemnetError(f"amd_order failed (status {status})")
    return order


def dof_permutation(coords, u, v):
    """Nested-dissection permutation of the dofs: ``perm[k]`` is eliminated k-th.

    ``coords`` (n_dof, 2) node position of each dof, ``u, v`` coupled dof pairs
    (the matrix pattern, or one pair per element end).  METIS orders the node
    graph with every node weighted by its dof count; dofs of one node stay
    contiguous and in their original order.
    """
    node, indptr, indices = node_graph(coords, u, v)
    weight = np.bincount(node)
    return _expand(node, metis_nested_dissection(indptr, indices, weight))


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


@lru_cache(maxsize=1)
def _amd_order():
    """``amd_order`` (32-bit) of the ``libamd`` that cvxopt's ``libcholmod``
    links, or None where it cannot be found."""
    import ctypes

    from femnet.solvers.cholmod import cvxopt_cholmod_path
    try:
        path = cvxopt_cholmod_path()
        fn = ctypes.CDLL(path).amd_order if path else None
    except (OSError, AttributeError, ImportError):
        return None
    if fn is not None:
        fn.argtypes = [ctypes.c_int] + [ctypes.c_void_p] * 5
        fn.restype = ctypes.c_int
    return fn
