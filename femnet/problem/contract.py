"""Optional contraction of ultra-short segments (``min_length``; ``femnet solve --min-segment``).

Problems are solved as given; only when asked are segments shorter than
``min_length`` made rigid by merging their end nodes (the exact rigid-link
limit, as the generators do by default).  Supports and loads of merged nodes
move to the representative (the smallest node index, whose position is
kept); cells and inclusions, placed by position, find their nodes on the
contracted problem.  The solution is mapped back: merged nodes report their
representative's displacement, contracted segments report NaN member forces.
"""

import numpy as np

from femnet.errors import FemnetError, arg
from femnet.frame.graph import contract_segments


def contract(problem, min_length):
    """``(contracted problem, node_map (n,), kept (m,) bool)``; ``node_map``
    maps old nodes to new ones, ``kept`` marks segments that survive."""
    n = problem.n_nodes
    short = problem.segment_lengths() < min_length
    if not short.any():
        return problem, np.arange(n), np.ones(problem.n_segments, bool)
    rep, _, kept = contract_segments(n, problem.segments, short)
    reps, new = np.unique(rep, return_inverse=True)
    seg = new[problem.segments]
    fil = problem.filament[kept]
    counts = np.bincount(fil, minlength=problem.n_fibres)
    if np.any(counts == 0):
        raise FemnetError(f"{arg('min_length')} {min_length:g} contracts fibre "
                          f"{int(np.argmin(counts))} entirely")
    m_new, dim = len(reps), problem.dim
    fix = np.zeros((m_new, dim + 1), bool)
    np.logical_or.at(fix, new, problem.fix)
    pres = np.zeros((m_new, dim))
    np.add.at(pres, new, np.where(problem.fix[:, :dim], problem.prescribed, 0.0))
    cnt = np.zeros((m_new, dim))
    np.add.at(cnt, new, problem.fix[:, :dim].astype(float))
    pres = np.divide(pres, cnt, out=np.zeros_like(pres), where=cnt > 0)
    if np.any(np.where(problem.fix[:, :dim], problem.prescribed - pres[new], 0.0) != 0):
        raise FemnetError(f"{arg('min_length')} would merge nodes with different prescribed "
                          "displacements")
    merged = new[problem.pair_nodes[:, 0]] == new[problem.pair_nodes[:, 1]]
    if merged.any():
        k = int(np.argmax(merged))
        raise FemnetError(f"{arg('min_length')} {min_length:g} merges the two nodes of pair {k}")
    force = np.zeros((m_new, dim))
    np.add.at(force, new, problem.force)
    out = type(problem)(
        points=problem.points[reps], segments=seg[kept], filament=fil,
        fibre_start=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        fibre_mu=problem.fibre_mu, fibre_kappa=problem.fibre_kappa,
        fibre_kappa_t=problem.fibre_kappa_t,
        joint=problem.joint[reps], k_theta=problem.k_theta[reps], fix=fix, prescribed=pres,
        force=force, moment_node=new[problem.moment_node], moment_fibre=problem.moment_fibre,
        moment_value=problem.moment_value, dipole_node=new[problem.dipole_node],
        dipole_fibre=problem.dipole_fibre, dipole_delta=problem.dipole_delta, box=problem.box,
        pair_nodes=new[problem.pair_nodes], pair_force=problem.pair_force,
        cell_centre=problem.cell_centre, cell_radius=problem.cell_radius,
        cell_angle=problem.cell_angle, cell_force=problem.cell_force, cell_pairs=problem.cell_pairs,
        inclusion_centre=problem.inclusion_centre, inclusion_radius=problem.inclusion_radius,
        inclusion_value=problem.inclusion_value, inclusion_imposed=problem.inclusion_imposed,
        shift=None if problem.shift is None else problem.shift[kept],
        strain=problem.strain, closed=problem.closed, metadata=dict(problem.metadata))
    if out.box is not None:
        # merged nodes moved to their representative: re-derive the image shifts
        old_v = problem.segment_vectors()[kept]
        pa, pb = out.points[out.segments[:, 0]], out.points[out.segments[:, 1]]
        out.shift = np.round((pa + old_v - pb) / out.box).astype(np.int64)
    return out, new, kept
