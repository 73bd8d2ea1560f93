"""Per-network contributions to the ensemble accumulators.

Everything is binned in the frame of the filament axis ``n`` of the origin
crosslink (``n`` is the x axis, ``theta`` the angle of ``r`` from ``n``):
node positions and displacements are rotated by ``-angle(n)``.

Accumulators of one network (all plain sums, so that ensembles add):

- ``polar`` (nr, nt, NPOLAR): per polar cell, node count, the 6 response
  components ``V`` and their squares, over free nodes (the origin
  and the wall nodes excluded).  ``V = (G00, G01, G10, G11, D0, D1)``
  where ``G[i, j]`` is displacement component *i* for a unit force
  along *j* (``j = 0``: parallel to n, 1: perpendicular) and ``D`` the
  dipole displacement (delta = 1).
- ``energy`` (nr, NENERGY): per radial bin, segment energies (stretch, bend)
  for the parallel force, the perpendicular force and the dipole;
  a segment goes to the bin of its midpoint.
- ``cart`` (nc, nc, NCART): Cartesian cells over ``[-R, R]^2``, node count and
  the 6 components of ``V`` (mean fields, Figs 2-3).
- ``scalars`` (NSCALAR,): per-network numbers, see :data:`SCALAR_FIELDS`.

Radial bins split ``(0, R]`` evenly, angular bins ``[0, 2 pi)``; a node at
exactly ``r = R`` (never free) would fall in the last bin.
"""

from dataclasses import dataclass

import numpy as np

from femnet.analysis.affine import affine_tensor
from femnet.analysis.modes import rotation

#: response components binned on the grids, in the n-frame
RESPONSE_FIELDS = ("G00", "G01", "G10", "G11", "D0", "D1")
POLAR_FIELDS = ("count",) + RESPONSE_FIELDS + tuple(f"{c}_sq" for c in RESPONSE_FIELDS)
CART_FIELDS = ("count",) + RESPONSE_FIELDS
ENERGY_FIELDS = ("par_stretch", "par_bend", "perp_stretch", "perp_bend",
                 "dip_stretch", "dip_bend")
#: per-network scalars; ``C_in_*`` is the exact affine Voigt tensor
#: (xx, yy, xy) of the segments whose midpoint lies within ``R/2``, per that
#: disc's area, ``C_disc_*`` the same over the whole disc
SCALAR_FIELDS = (
    ("networks", "l_c", "n_nodes", "n_segments", "n_free", "n_contracted")
    + tuple(f"C_in_{i}{j}" for i in range(3) for j in range(3))
    + tuple(f"C_disc_{i}{j}" for i in range(3) for j in range(3))
    + ("E_par", "E_perp", "E_dip", "G00_origin", "G01_origin", "G10_origin", "G11_origin"))
NPOLAR, NCART, NENERGY, NSCALAR = (len(POLAR_FIELDS), len(CART_FIELDS),
                                   len(ENERGY_FIELDS), len(SCALAR_FIELDS))
#: load cases solved per network, in this order
LOADS = (("monopole", {"angle": 0}), ("monopole", {"angle": 90}), ("dipole", {}))


@dataclass(frozen=True)
class Grid:
    """Bin layout: ``nr`` radial bins over (0, R], ``nt`` angular over [0, 2pi),
    ``nc`` x ``nc`` Cartesian cells over [-R, R]^2."""

    R: float
    nr: int = 20
    nt: int = 64
    nc: int = 24

    @classmethod
    def of(cls, params):
        """The grid of a run's parameter dict (keys ``R``, ``nr``, ``nt``, ``nc``)."""
        return cls(R=float(params["R"]), nr=int(params["nr"]), nt=int(params["nt"]),
                   nc=int(params["nc"]))

    def r_edges(self):
        return np.linspace(0.0, self.R, self.nr + 1)

    def r_centres(self):
        e = self.r_edges()
        return 0.5 * (e[1:] + e[:-1])

    def theta_centres(self):
        return (np.arange(self.nt) + 0.5) * (2 * np.pi / self.nt)

    def annulus_areas(self):
        e = self.r_edges()
        return np.pi * (e[1:] ** 2 - e[:-1] ** 2)

    def cart_centres(self):
        h = 2 * self.R / self.nc
        return -self.R + (np.arange(self.nc) + 0.5) * h

    def radial_index(self, r):
        return np.minimum((r * (self.nr / self.R)).astype(np.int64), self.nr - 1)

    def polar_index(self, xy):
        """Flat cell index ``ir * nt + it`` of n-frame positions ``xy`` (k, 2)."""
        return self.polar_cell(xy[:, 0], xy[:, 1], np.hypot(xy[:, 0], xy[:, 1]))

    def polar_cell(self, x, y, r):
        """:meth:`polar_index` of the positions ``(x, y)`` (arrays of one shape)
        at distances ``r = hypot(x, y)``."""
        theta = np.arctan2(y, x)
        it = np.floor(theta * (self.nt / (2 * np.pi))).astype(np.int64) % self.nt
        return self.radial_index(r) * self.nt + it

    def cart_index(self, xy):
        """Flat Cartesian cell ``iy * nc + ix``; -1 outside ``[-R, R]^2``."""
        return self.cart_cell(xy[:, 0], xy[:, 1])

    def cart_cell(self, x, y):
        """:meth:`cart_index` of the positions ``(x, y)`` (arrays of one shape)."""
        h = 2 * self.R / self.nc
        ix = np.floor((x + self.R) / h).astype(np.int64)
        iy = np.floor((y + self.R) / h).astype(np.int64)
        ok = (ix >= 0) & (ix < self.nc) & (iy >= 0) & (iy < self.nc)
        return np.where(ok, iy * self.nc + ix, -1)


def binned_where(index, keep, values, size):
    """The sums of ``values`` (list of arrays of ``index``'s shape) per bin
    ``index`` where ``keep``, as (size, len(values)): the result of
    :func:`binned` on the kept entries (in the same order, the same sums),
    without gathering them (the others go to a bin past ``size``, dropped)."""
    idx = np.where(keep, index, size).ravel()
    out = np.empty((size, len(values)))
    for c, v in enumerate(values):
        out[:, c] = np.bincount(idx, weights=np.ravel(v), minlength=size + 1)[:size]
    return out


def binned(index, values, size):
    """Column-wise ``bincount``: the sums of the rows of ``values`` (k, c) per
    bin ``index`` (k,) in ``0 .. size-1``, as (size, c) (empty bins 0)."""
    out = np.empty((size, values.shape[1]))
    for c in range(values.shape[1]):
        out[:, c] = np.bincount(index, weights=values[:, c], minlength=size)
    return out


def response_tensor(net, sols):
    """Lab-frame response of every node: ``G`` (n, 2, 2) and dipole ``D`` (n, 2).

    ``G[:, :, 0]`` is the displacement for a unit force along ``n``,
    ``G[:, :, 1]`` for one along ``n`` rotated by +90 degrees, so by linearity a
    unit force at angle ``alpha`` from ``n`` displaces the nodes by
    ``cos(alpha) G[:, :, 0] + sin(alpha) G[:, :, 1]``.
    """
    G = np.stack([sols[0].displacement, sols[1].displacement], axis=-1)
    return G, sols[2].displacement


def bin_response(net, sols, grid):
    """The accumulators of one solved network (see module docstring).

    ``sols`` are the solutions of :data:`LOADS` in that order.
    Returns dict ``polar``, ``energy``, ``cart``, ``scalars``.
    """
    n = net.n_axis()
    Rm = rotation(-np.arctan2(n[1], n[0]))
    G, D = response_tensor(net, sols)
    free = ~net.boundary
    free[net.origin] = False
    xy = net.points[free] @ Rm.T
    # n-frame tensor: G' = Rm G Rm^T (force axes are already n-frame: j = par/perp);
    # the sum over b written out: the einsum's sums, bit for bit, 2.6x faster
    Gf = G[free]
    Gn = Rm[None, :, 0, None] * Gf[:, None, 0, :] + Rm[None, :, 1, None] * Gf[:, None, 1, :]
    Dn = D[free] @ Rm.T
    V = np.column_stack([Gn.reshape(-1, 4), Dn])
    k = len(V)
    pidx = grid.polar_index(xy)
    polar = binned(pidx, np.column_stack([np.ones(k), V, V * V]), grid.nr * grid.nt)
    cidx = grid.cart_index(xy)
    ok = cidx >= 0
    cart = binned(cidx[ok], np.column_stack([np.ones(ok.sum()), V[ok]]), grid.nc * grid.nc)

    a = net.segments[:, 0]
    vec = net.segment_vectors()
    mid = net.points[a] + 0.5 * vec
    ridx = grid.radial_index(np.hypot(mid[:, 0], mid[:, 1]))
    e = np.column_stack([x for s in sols for x in (s.stretch_energy, s.bend_energy)])
    energy = binned(ridx, e, grid.nr)

    inner = np.hypot(mid[:, 0], mid[:, 1]) < 0.5 * grid.R
    sub = type(net)(**{**net.__dict__, "segments": net.segments[inner],
                       "filament": net.filament[inner]})
    C_in = affine_tensor(sub, np.pi * (0.5 * grid.R) ** 2)
    C_disc = affine_tensor(net, np.pi * grid.R ** 2)
    Go = np.einsum("ab,bj->aj", Rm, G[net.origin]).ravel()
    scalars = np.concatenate([
        [1.0, net.l_c, net.n_nodes, net.n_segments, k, net.n_contracted],
        C_in.ravel(), C_disc.ravel(),
        [sols[0].energy, sols[1].energy, sols[2].energy], Go])
    return dict(polar=polar.reshape(grid.nr, grid.nt, NPOLAR),
                energy=energy, cart=cart.reshape(grid.nc, grid.nc, NCART),
                scalars=scalars)
