"""Generated networks as problems, so the Mikado pipelines and user files meet.

A :class:`~femnet.network.model.Network` becomes a
:class:`~femnet.problem.model.Problem` with one fibre per filament chain
(its segments followed node to node, in whatever order the generator lists
them; a lattice line that wraps the box is a closed fibre, :func:`filament_chains`),
every crosslink hinged, wall points fixed in x and y (rotation free), the
network's ``mu`` and ``kappa`` on every fibre, and, for periodic networks,
the box and image shifts.  The dof numbering of the problem equals the
network's (same filaments, same nodes), so both solve to the same rounding.
A 3D network (``points`` (n, 3)) gives a 3D problem; one whose segments end
off their nodes (``end_offset``, the rods' "tie" crosslinks) has no problem
file form and is refused.
"""

import numpy as np

from femnet.problem.model import Problem


def network_to_problem(net, force=None, joint=None, k_theta=None, mu=None, kappa=None,
                       dipole=None):
    """``Problem`` of a generated network; ``force`` (dim,) puts a point force on
    the origin crosslink (if the network has one), ``dipole`` (a shift delta)
    the motor dipole of :func:`femnet.frame.loads.dipole_load` there (the
    image of the origin on its first filament shifted by delta).  The origin,
    seed and generation parameters go into ``metadata``.

    ``joint`` (``"hinged"`` | ``"welded"`` | ``"spring"``, with ``k_theta``
    for springs), ``mu`` and ``kappa`` replace the network's own crosslink
    kind and moduli on every crosslink and fibre; what was replaced is listed
    in ``metadata["overrides"]`` (the generator's ``l_b`` and ``lam`` there
    describe the network as generated)."""
    from femnet.errors import FemnetError
    from femnet.frame.dofs import JOINT_KINDS
    if k_theta is not None and joint != "spring":
        raise FemnetError("k_theta applies to spring crosslinks (joint='spring')")
    if joint == "spring" and k_theta is None:
        raise FemnetError("joint='spring' needs k_theta")
    if getattr(net, "end_offset", None) is not None:
        raise FemnetError("the network's segments end off their nodes (end_offset: tied rod "
                          "crosslinks), which a problem file cannot hold; generate it with "
                          "crosslink='midpoint'")
    n, dim = net.points.shape
    order, head, closed = filament_chains(net.segments, net.filament, n)
    seg, fil = net.segments[order], net.filament[order]
    # one fibre per chain: a new fibre starts where the filament or the chain changes
    brk = np.ones(len(seg), bool)
    brk[1:] = (fil[1:] != fil[:-1]) | (head[1:] != head[:-1])
    fibre = np.cumsum(brk) - 1
    start = np.concatenate([np.nonzero(brk)[0], [len(seg)]])
    nf = len(start) - 1
    fix = net.fix
    prob = Problem(points=np.asarray(net.points, float), segments=np.asarray(seg, np.int64),
                   filament=fibre.astype(np.int64), fibre_start=start.astype(np.int64),
                   fibre_mu=np.full(nf, float(net.mu)), fibre_kappa=np.full(nf, float(net.kappa)),
                   joint=net.joint.copy(), k_theta=net.k_theta.copy(), fix=fix,
                   prescribed=np.zeros((n, dim)), force=np.zeros((n, dim)),
                   moment_value=np.zeros((0,) + (3,) * (dim == 3)),
                   box=None if net.box is None else np.asarray(net.box, float),
                   shift=None if net.box is None else np.asarray(net.shift[order], np.int64),
                   closed=closed[brk])
    meta = {"generator": "femnet", "seed": int(net.seed), "L": float(net.L),
            "L_over_lc": float(net.L_over_lc), "lam": float(net.lam), "l_b": float(net.l_b),
            "R": None if not np.isfinite(net.R) else float(net.R)}
    if net.origin >= 0:
        meta["origin"] = int(net.origin)
        if force is not None:
            prob.force[net.origin] = np.asarray(force, float)
        if dipole is not None:
            f0 = net.origin_filaments[0]
            at = (fil == f0) & (seg == net.origin).any(axis=1)
            prob.dipole_node = np.array([net.origin], np.int64)
            prob.dipole_fibre = fibre[at][:1].astype(np.int64)
            prob.dipole_delta = np.array([float(dipole)])
    elif force is not None or dipole is not None:
        raise FemnetError("the network has no origin crosslink to load")
    overrides = {}
    if joint is not None:
        prob.joint[:] = JOINT_KINDS[joint]
        prob.k_theta[:] = 0.0 if k_theta is None else float(k_theta)
        overrides["crosslinks"] = joint
        if k_theta is not None:
            overrides["k_theta"] = float(k_theta)
    for name, value, target in (("mu", mu, prob.fibre_mu), ("kappa", kappa, prob.fibre_kappa)):
        if value is not None:
            target[:] = float(value)
            overrides[name] = float(value)
    if overrides:
        meta["overrides"] = overrides
    prob.metadata = meta
    return prob


def filament_chains(seg, fil, n_nodes):
    """The segments of every filament as node chains: ``(order, head, closed)``.

    Each segment ``a -> b`` of a filament is followed by the segment of the
    same filament that starts at ``b`` (segments point along ``+t``; a
    generator may list them in any order, a lattice line that wraps the box
    included).  ``order`` (m,) lists the segments chain by chain, each in node
    order; ``head`` (m,) is the first segment of each one's chain (a ring, a
    fully kept periodic line, starts at its lowest segment index); ``closed``
    (m,) whether that chain is a ring.  Vectorised: pointer jumping over the
    successor links, O(m log m).
    """
    from femnet.errors import FemnetError
    m = len(seg)
    idx = np.arange(m)
    for end, word in ((0, "leaves"), (1, "enters")):
        key = np.sort(np.asarray(fil, np.int64) * n_nodes + seg[:, end])
        twice = key[1:] == key[:-1]
        if twice.any():
            f, node = divmod(int(key[1:][twice][0]), n_nodes)
            raise FemnetError(f"filament {f} {word} node {node} twice: its segments are no chain")
    ka = np.asarray(fil, np.int64) * n_nodes + seg[:, 0]
    kb = np.asarray(fil, np.int64) * n_nodes + seg[:, 1]
    by_a = np.argsort(ka)
    at = np.minimum(np.searchsorted(ka[by_a], kb), max(m - 1, 0))
    succ = np.where(ka[by_a][at] == kb, by_a[at], -1) if m else idx
    steps = max(1, int(m).bit_length())
    # each chain's lowest segment and whether the chain ends (jumping along the successors)
    nxt, low = np.where(succ >= 0, succ, idx), idx.copy()
    for _ in range(steps):
        low = np.minimum(low, low[nxt])
        nxt = nxt[nxt]
    ring = succ[nxt] >= 0
    head_of_ring = ring & (low == idx)
    succ = np.where((succ >= 0) & head_of_ring[np.maximum(succ, 0)], -1, succ)   # cut each ring there
    pred = np.full(m, -1)
    pred[succ[succ >= 0]] = idx[succ >= 0]
    # distance from the chain's head (jumping along the predecessors)
    up, rank = np.where(pred >= 0, pred, idx), (pred >= 0).astype(np.int64)
    for _ in range(steps):
        rank = rank + rank[up]
        up = up[up]
    order = np.lexsort((rank, up, fil))
    return order, up[order], ring[order]
