"""Generated networks as problems, so the Mikado pipelines and user files meet.

A :class:`~femnet.network.model.Network` becomes a
:class:`~femnet.problem.model.Problem` with one fibre per filament chain,
every crosslink hinged, wall points fixed in x and y (rotation free), the
network's ``mu`` and ``kappa`` on every fibre, and, for periodic networks,
the box and image shifts.  The dof numbering of the problem equals the
network's (same filaments, same nodes), so both solve to the same rounding.
"""

import numpy as np

from femnet.problem.model import Problem


def network_to_problem(net, force=None, **_):
    """``Problem`` of a generated network; ``force`` (2,) puts a point force on
    the origin crosslink (if the network has one).  The origin, seed and
    generation parameters go into ``metadata``."""
    seg, fil = net.segments, net.filament
    # segments are ordered filament by filament along +t; a new fibre starts
    # where the filament changes or the chain breaks
    brk = np.ones(len(seg), bool)
    brk[1:] = (fil[1:] != fil[:-1]) | (seg[1:, 0] != seg[:-1, 1])
    fibre = np.cumsum(brk) - 1
    start = np.concatenate([np.nonzero(brk)[0], [len(seg)]])
    nf = len(start) - 1
    n = net.n_nodes
    fix = net.fix
    prob = Problem(points=np.asarray(net.points, float), segments=np.asarray(seg, np.int64),
                   filament=fibre.astype(np.int64), fibre_start=start.astype(np.int64),
                   fibre_mu=np.full(nf, float(net.mu)), fibre_kappa=np.full(nf, float(net.kappa)),
                   joint=net.joint.copy(), k_theta=net.k_theta.copy(), fix=fix,
                   prescribed=np.zeros((n, 2)), force=np.zeros((n, 2)),
                   box=None if net.box is None else np.asarray(net.box, float),
                   shift=None if net.box is None else np.asarray(net.shift, np.int64),
                   closed=np.zeros(nf, bool))
    meta = {"generator": "femnet", "seed": int(net.seed), "L": float(net.L),
            "L_over_lc": float(net.L_over_lc), "lam": float(net.lam), "l_b": float(net.l_b),
            "R": None if not np.isfinite(net.R) else float(net.R)}
    if net.origin >= 0:
        meta["origin"] = int(net.origin)
        if force is not None:
            prob.force[net.origin] = np.asarray(force, float)
    prob.metadata = meta
    return prob
