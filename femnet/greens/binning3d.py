"""Responses of many 3D sources binned in each source's frame, beside the continuum.

Every source's nodes (minimum image, ``r < R = W/2``, the source itself
excluded) go to the :class:`~femnet.ensemble.grid3d.Grid3D` cell of their
distance and of the cosine of their angle to the load direction (the force;
``n`` for the dipole), with the spherical components of the network's
displacement and, for the two forces, of the periodic continuum Green's
function of the network's own ``G`` and ``nu``
(:func:`femnet.continuum.greens3d.periodic_greens3d`) at the same nodes,
whose node sums ``u . uc``, ``|uc|^2``, ``|u - uc|^2`` give the projection and
the relative difference per shell (:mod:`femnet.ensemble.grid3d`).  Both
fields have zero mean over the nodes: the network's by construction
(:func:`~femnet.greens.runner.source_blocks`), the continuum's as sampled here
(its mean over the nodes is removed, the discrete counterpart of its zero
volume mean).  The perpendicular force's field and its continuum are also
resolved in the azimuth about ``f`` measured from ``n`` (``azimuth``:
``cos 2 phi``, ``sin 2 phi`` moments per cell, :mod:`femnet.ensemble.grid3d`).
"""

import numpy as np

from femnet.continuum.greens3d import periodic_greens3d
from femnet.ensemble.grid import ENERGY_FIELDS, binned
from femnet.ensemble.grid3d import NAZIMUTH, NSCALAR3, NSHELL, azimuth2, spherical_components
from femnet.greens.sources import axes
from femnet.network.periodic import minimum_image


def empty_accumulators3d(grid):
    return dict(shell=np.zeros((grid.nr, grid.nt, NSHELL)), energy=np.zeros((grid.nr, len(ENERGY_FIELDS))),
                scalars=np.zeros(NSCALAR3), azimuth=np.zeros((grid.nr, grid.nt, NAZIMUTH)))


def continuum_columns(x, box, nu, G, directions):
    """(S, n, 3) periodic continuum displacements at ``x`` (S, n, 3) (positions
    relative to each source) for unit forces ``directions`` (S, 3), mean over
    the nodes removed; source points themselves get 0."""
    r = np.linalg.norm(x, axis=-1)
    at = r == 0
    Gx = periodic_greens3d(np.where(at[..., None], 1.0, x), box, nu, mu=G)          # (S, n, 3, 3)
    u = np.einsum("snij,sj->sni", Gx, directions)
    u[at] = 0.0
    return u - u.mean(axis=1, keepdims=True)


def bin_sources3d(net, nodes, filaments, perp, U, Eseg, grid, acc, G, nu):
    """Add a block of ``S`` solved 3D sources to ``acc`` (:func:`empty_accumulators3d`).

    ``U`` (n, 3, 3 S) mean-free node displacements and ``Eseg`` (m, 2, 3 S)
    segment energies of the columns of
    :func:`~femnet.greens.sources.source_columns` (parallel forces,
    perpendicular forces along ``perp`` (S, 3), dipoles: NaN when not solved);
    ``G``, ``nu`` the network's isotropic moduli (units of ``mu``) for the
    continuum.  Returns the number of binned nodes per source (S,).
    """
    S = len(nodes)
    box = np.asarray(net.box, float)
    n = axes(net, filaments)
    x = minimum_image(net.points[None] - net.points[nodes][:, None], box)              # (S, nn, 3)
    r = np.linalg.norm(x, axis=-1)
    keep = r < grid.R
    keep[np.arange(S), nodes] = False
    xh = x / np.where(r > 0, r, 1.0)[..., None]
    Us = U.reshape(U.shape[0], 3, 3, S).transpose(2, 3, 0, 1)                         # (load, S, nn, 3)
    dirs = (n, perp, n)
    cols = []
    for j, e in enumerate(dirs):                                                       # par, perp, dip
        ur, ut, up = spherical_components(Us[j], xh, e[:, None, :])
        cols.append((e, ur, ut, up))
    cidx = grid.cell_index(r[keep], np.stack([np.sum(xh * e[:, None, :], axis=-1) for e in dirs])[:, keep])
    V = [np.ones(keep.sum()), np.ones(keep.sum())]
    for j in range(3):
        _, ur, ut, up = cols[j]
        comp = [ur[keep], ut[keep], up[keep]]
        V += comp + [c * c for c in comp]
    cont = []
    for j in range(2):
        uc = continuum_columns(x, box, nu, G, dirs[j])
        e = dirs[j]
        cr, ct, cp = spherical_components(uc, xh, e[:, None, :])
        u = Us[j]
        if j == 1:
            uc_perp = uc
        cont += [cr[keep], ct[keep], cp[keep], np.sum(u * uc, axis=-1)[keep], np.sum(uc * uc, axis=-1)[keep],
                 np.sum((u - uc) ** 2, axis=-1)[keep]]
    # cells per load: parallel and dipole share theta from n, perp from its own direction
    load_of = [0, 1] + [0] * 6 + [1] * 6 + [2] * 6 + [0] * 6 + [1] * 6
    vals = np.column_stack(V + cont)
    size = grid.nr * grid.nt
    out = np.zeros((size, NSHELL))
    for j in range(3):
        sel = [q for q, l in enumerate(load_of) if l == j]
        out[:, sel] = binned(cidx[j], vals[:, sel], size)
    acc["shell"] += out.reshape(grid.nr, grid.nt, NSHELL)
    # the perpendicular force in the azimuth about f from n (grid3d.AZIMUTH_FIELDS)
    c2, s2 = (t[keep] for t in azimuth2(xh, perp[:, None, :], n[:, None, :]))
    comp = [cols[1][1][keep], cols[1][2][keep], cols[1][3][keep]] + cont[6:9]        # u_r,t,p then uc_r,t,p
    along = [np.sum(u * perp[:, None, :], axis=-1)[keep] for u in (Us[1], uc_perp)]    # u . f, uc . f
    A = ([c2, s2, c2 * c2, c2 * s2, s2 * s2] + [q * t for q in comp for t in (c2, s2)]
         + [q * t for q in along for t in (1.0, c2, s2)])
    acc["azimuth"] += binned(cidx[1], np.column_stack(A), size).reshape(grid.nr, grid.nt, NAZIMUTH)

    mid = net.points[net.segments[:, 0]] + 0.5 * net.segment_vectors()
    rm = np.linalg.norm(minimum_image(mid[None] - net.points[nodes][:, None], box), axis=-1)
    inside = rm < grid.R                                                               # (S, m)
    E = Eseg.reshape(Eseg.shape[0], 2, 3, S).transpose(3, 0, 2, 1)                   # (S, m, 3, 2)
    acc["energy"] += binned(grid.radial_index(rm[inside]), E[inside].reshape(-1, len(ENERGY_FIELDS)), grid.nr)
    return keep.sum(axis=1)
