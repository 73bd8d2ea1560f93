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
from femnet.ensemble.grid import NCART, NENERGY, NPOLAR, NSCALAR, binned_where
from femnet.greens.sources import axes
from femnet.network.periodic import minimum_image


def empty_accumulators(grid):
    return dict(polar=np.zeros((grid.nr, grid.nt, NPOLAR)), energy=np.zeros((grid.nr, NENERGY)),
                cart=np.zeros((grid.nc, grid.nc, NCART)), scalars=np.zeros(NSCALAR))


def _to_frame(vx, vy, c, s):
    """Rotate lab vectors ``(vx, vy)`` (S, n) by ``-phi`` per source (``c, s``
    (S, 1) cos, sin): their n-frame components ``(x', y')``."""
    return c * vx + s * vy, -s * vx + c * vy


def bin_sources(net, nodes, filaments, U, Eseg, Etot, grid, acc):
    """Add a block of ``S`` solved sources to ``acc`` (from :func:`empty_accumulators`).

    ``U`` (n, 2, 3 S) mean-free node displacements and ``Eseg`` (m, 2, 3 S)
    segment (stretch, bend) energies of the columns of
    :func:`~femnet.greens.sources.source_columns` (dipole columns NaN when not
    solved), ``Etot`` (3 S,) total energies.  Node entries are summed per
    bin in the order (source, node), segment energies in the order (segment,
    source) (:func:`~femnet.ensemble.grid.binned_where`).
    """
    S = len(nodes)
    box = net.box
    nv = axes(net, filaments)
    c, s = nv[:, :1], nv[:, 1:]
    U4 = U.reshape(U.shape[0], 2, 3, S)
    Un = [_to_frame(U4[:, 0, j].T, U4[:, 1, j].T, c, s) for j in range(3)]       # n-frame, 2 x (S, n)
    px, py = (np.ascontiguousarray(a) for a in net.points.T)
    sx, sy = px[nodes][:, None], py[nodes][:, None]
    x, y = _to_frame(minimum_image(px - sx, box[0]), minimum_image(py - sy, box[1]), c, s)   # (S, n)
    r = np.hypot(x, y)
    keep = r < grid.R
    keep[np.arange(S), nodes] = False                                              # the source itself
    V = [Un[0][0], Un[1][0], Un[0][1], Un[1][1], Un[2][0], Un[2][1]]               # G00 G01 G10 G11 D0 D1
    acc["polar"] += binned_where(grid.polar_cell(x, y, r), keep, [keep] + V + [v * v for v in V],
                                 grid.nr * grid.nt).reshape(grid.nr, grid.nt, NPOLAR)
    cidx = grid.cart_cell(x, y)
    ok = keep & (cidx >= 0)
    acc["cart"] += binned_where(cidx, ok, [ok] + V, grid.nc * grid.nc).reshape(grid.nc, grid.nc, NCART)

    mid = net.points[net.segments[:, 0]] + 0.5 * net.segment_vectors()
    rm = np.hypot(minimum_image(mid[:, :1] - sx.T, box[0]), minimum_image(mid[:, 1:] - sy.T, box[1]))
    inside = rm < grid.R                                                           # (m, S)
    E4 = Eseg.reshape(Eseg.shape[0], 2, 3, S)
    E = [E4[:, q, j] for j in range(3) for q in range(2)]                          # (m, S) each
    acc["energy"] += binned_where(grid.radial_index(rm), inside, E, grid.nr)

    C = affine_tensor(net, float(box[0] * box[1])).ravel()
    Go = np.stack([np.stack([Un[j][i][np.arange(S), nodes] for j in range(2)], axis=-1)
                   for i in range(2)], axis=1)                                     # (S, 2, 2): [i, j]
    Et = Etot.reshape(3, S)
    rows = np.column_stack([
        np.ones(S), np.full(S, net.l_c), np.full(S, net.n_nodes), np.full(S, net.n_segments),
        keep.sum(axis=1), np.full(S, net.n_contracted), np.tile(C, (S, 1)), np.tile(C, (S, 1)),
        Et.T, Go.reshape(S, 4)])
    acc["scalars"] += rows.sum(axis=0)
    return acc
