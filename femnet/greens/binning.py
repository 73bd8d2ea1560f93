r"""Responses of many sources binned into the disc ensembles' accumulators.

Every source is binned exactly like the origin of a disc network
(:mod:`femnet.ensemble.grid`): positions relative to the source by minimum
image, rotated into its n-frame, nodes with ``r < W/2`` (the source itself
excluded) into the polar and Cartesian grids, segments by the minimum-image
distance of their midpoint into the radial energy bins.  The accumulators of a
network are the plain sums over its sources, so ``femnet modes`` and
``femnet plot`` read a greens file as they read a disc ensemble; the
``scalars`` row is summed per *source sample*: its ``networks`` entry counts
source samples (the file's ``n_done`` counts networks), and every
normalisation by it (energy per area per source, affine tensor) is per source.
``C_in`` and ``C_disc`` are both the affine tensor of the whole box.

Without dipole columns the dipole fields are NaN (not zero).
"""

import numpy as np

from femnet.analysis.affine import affine_tensor
from femnet.ensemble.grid import NCART, NENERGY, NPOLAR, NSCALAR, binned
from femnet.greens.sources import axes
from femnet.network.periodic import minimum_image


def empty_accumulators(grid):
    return dict(polar=np.zeros((grid.nr, grid.nt, NPOLAR)), energy=np.zeros((grid.nr, NENERGY)),
                cart=np.zeros((grid.nc, grid.nc, NCART)), scalars=np.zeros(NSCALAR))


def _to_frame(v, c, s):
    """Rotate (S, n, 2) lab vectors by ``-phi`` per source (``c, s`` (S,) cos, sin)."""
    return np.stack([c[:, None] * v[..., 0] + s[:, None] * v[..., 1],
                     -s[:, None] * v[..., 0] + c[:, None] * v[..., 1]], axis=-1)


def bin_sources(net, nodes, filaments, U, Eseg, Etot, grid, acc):
    """Add a block of ``S`` solved sources to ``acc`` (from :func:`empty_accumulators`).

    ``U`` (n, 2, 3 S) mean-free node displacements and ``Eseg`` (m, 2, 3 S)
    segment (stretch, bend) energies of the columns of
    :func:`~femnet.greens.sources.source_columns` (dipole columns NaN when not
    solved), ``Etot`` (3 S,) total energies.
    """
    S = len(nodes)
    box = net.box
    nv = axes(net, filaments)
    c, s = nv[:, 0], nv[:, 1]
    U3 = U.reshape(U.shape[0], 2, 3, S).transpose(3, 2, 0, 1)                   # (S, 3, n, 2)
    Un = [_to_frame(U3[:, j], c, s) for j in range(3)]                            # n-frame, (S, n, 2)
    xy = _to_frame(minimum_image(net.points[None] - net.points[nodes][:, None], box), c, s)
    r = np.hypot(xy[..., 0], xy[..., 1])
    keep = r < grid.R
    keep[np.arange(S), nodes] = False                                              # the source itself
    V = np.stack([Un[0][..., 0], Un[1][..., 0], Un[0][..., 1], Un[1][..., 1],
                  Un[2][..., 0], Un[2][..., 1]], axis=-1)[keep]                  # (k, 6)
    pts = xy[keep]
    k = len(V)
    acc["polar"] += binned(grid.polar_index(pts), np.column_stack([np.ones(k), V, V * V]),
                            grid.nr * grid.nt).reshape(grid.nr, grid.nt, NPOLAR)
    cidx = grid.cart_index(pts)
    ok = cidx >= 0
    acc["cart"] += binned(cidx[ok], np.column_stack([np.ones(ok.sum()), V[ok]]),
                           grid.nc * grid.nc).reshape(grid.nc, grid.nc, NCART)

    mid = net.points[net.segments[:, 0]] + 0.5 * net.segment_vectors()
    rm = np.hypot(*np.moveaxis(minimum_image(mid[None] - net.points[nodes][:, None], box), -1, 0))
    inside = rm < grid.R                                                           # (S, m)
    E = Eseg.reshape(Eseg.shape[0], 2, 3, S).transpose(3, 0, 2, 1)               # (S, m, 3, 2)
    acc["energy"] += binned(grid.radial_index(rm[inside]), E[inside].reshape(-1, NENERGY), grid.nr)

    C = affine_tensor(net, float(box[0] * box[1])).ravel()
    Go = np.stack([_at_source(Un[0], nodes), _at_source(Un[1], nodes)], axis=-1)              # (S, 2, 2): [i, j]
    Et = Etot.reshape(3, S)
    rows = np.column_stack([
        np.ones(S), np.full(S, net.l_c), np.full(S, net.n_nodes), np.full(S, net.n_segments),
        keep.sum(axis=1), np.full(S, net.n_contracted), np.tile(C, (S, 1)), np.tile(C, (S, 1)),
        Et.T, Go.reshape(S, 4)])
    acc["scalars"] += rows.sum(axis=0)
    return acc


def _at_source(Un, nodes):
    """(S, 2) n-frame displacement of each source node in its own column."""
    return Un[np.arange(len(nodes)), nodes]
