r"""Bins and fields of the 3D point-force accumulators (``femnet greens --dim 3``).

Every source is binned in its own frame: the field point ``x`` (minimum
image, relative to the source, ``r = |x| < R = W/2``) by ``r`` (``nr`` bins
over ``(0, R]``) and by ``cos theta = x_hat . e`` (``nt`` bins over
``[-1, 1]``), ``e`` the unit direction of the load (the force; the axis
``n`` for the motor dipole).  A displacement ``u`` is split into spherical
components about ``e``:

.. math::

    u_r = \mathbf u\cdot\hat{\mathbf x},\qquad
    u_\theta = \mathbf u\cdot\frac{\cos\theta\,\hat{\mathbf x} - \mathbf e}{\sin\theta},\qquad
    u_\phi = \mathbf u\cdot\frac{\mathbf e\times\hat{\mathbf x}}{\sin\theta}

(``theta`` from ``e``, ``e_r x e_theta = e_phi``).  For an isotropic
continuum ``u_phi = 0`` and Kelvin's solution is
``u_r = cos(theta) / (4 pi G r)``,
``u_theta = -(3 - 4 nu) sin(theta) / (16 pi G (1 - nu) r)``.

Accumulators of one network (plain sums over its sources):

- ``shell`` (nr, nt, NSHELL): per cell, the node count (``count``: cells by
  the angle to n, those of ``par`` and ``dip``; ``count_perp``: by the angle
  to the perpendicular force, those of ``perp``) and for each load
  (``par``: unit force along n, ``perp``: unit force perpendicular to n,
  ``dip``: the motor step) the sums of ``u_r, u_theta, u_phi`` and their
  squares; for the two forces also the continuum field ``uc`` (the periodic
  Kelvin solution of the network's own G and nu at the same nodes,
  :func:`femnet.continuum.greens3d.periodic_greens3d`) in the same
  components and the node sums ``u . uc``, ``|uc|^2``, ``|u - uc|^2``.
- ``energy`` (nr, NENERGY): segment energies by the distance of the segment
  midpoint (:data:`femnet.ensemble.grid.ENERGY_FIELDS`; ``bend`` includes
  twist).
- ``azimuth`` (nr, nt, NAZIMUTH): the perpendicular force's field resolved
  in the azimuth ``phi`` about ``f`` (:data:`AZIMUTH_FIELDS`, below).
- ``scalars`` (NSCALAR3,): :data:`SCALAR_FIELDS3`.

The azimuth of the perpendicular force.  Its cells (``count_perp``) are
rings about ``e = f``; the rod axis ``n`` (perpendicular to ``f``) picks a
direction in them.  ``phi`` is the azimuth about ``f`` measured from ``n``,
in the right-handed frame ``(n, f x n, f)``:
``cos phi = x_hat . n / sin theta``, ``sin phi = x_hat . (f x n) / sin theta``.
An isotropic continuum is axisymmetric about ``f``: nothing depends on
``phi``.  A straight rod along ``n`` in an isotropic (on average) network
is, with the force, symmetric under the reflections ``phi -> -phi`` (the
mirror plane spanned by ``n`` and ``f``) and ``phi -> pi - phi`` (the plane
normal to ``n`` through the source), under which ``u_r``, ``u_theta`` are
even and ``u_phi`` is odd; so on average ``u_r`` and ``u_theta`` hold only
``cos 2k phi`` terms and ``u_phi`` only ``sin 2k phi`` terms, the leading
non-axisymmetric term is ``m = 2``, and the ``sin 2 phi`` part of ``u_r``,
``u_theta`` (``cos 2 phi`` of ``u_phi``) vanishes on average: a check.
Stored per cell, so that ``u ~ a_0 + a_c cos 2 phi + a_s sin 2 phi`` can be
fitted by least squares in every cell, exactly for any node distribution
(:func:`femnet.greens.shells3d.azimuthal_cells`), are the node sums of
``cos 2 phi``, ``sin 2 phi`` and their products (the Gram matrix; nodes on
the axis, ``sin theta < 1e-6``, count with ``cos 2 phi = sin 2 phi = 0``)
and of ``u_r, u_theta, u_phi`` and of the continuum's ``uc`` components
times ``cos 2 phi`` and ``sin 2 phi`` (the ``m = 0`` sums are ``shell``'s
``count_perp``, ``perp_ur``, ...), and of the displacement along the force,
``u_f = u . f`` (``perp_uf``; the continuum's ``perp_uc_f``), times 1,
``cos 2 phi`` and ``sin 2 phi``.  ``u_f`` is where a rod shows first: in
the plane normal to ``f`` the force moves the nodes along the rod more than
those beside it, a ``cos 2 phi`` modulation of ``u_f`` (of ``u_theta``
there) that ``u_r`` (0 in that plane) does not see.  Moments, not ``phi``
bins: five plus eighteen numbers per cell give the ``m = 2`` part without a
third binning axis, and ``m = 4`` and up (``phi`` bins would be needed for those) are
beyond what a few networks resolve.
"""

from dataclasses import dataclass

import numpy as np

LOADS3 = ("par", "perp", "dip")
#: per-cell fields, see the module docstring
SHELL_FIELDS = (("count", "count_perp")
                + tuple(f"{c}_{q}" for c in LOADS3 for q in ("ur", "ut", "up", "ur_sq", "ut_sq", "up_sq"))
                + tuple(f"{c}_{q}" for c in LOADS3[:2]
                        for q in ("uc_r", "uc_t", "uc_p", "u_dot_uc", "uc_sq", "diff_sq")))
#: per-cell azimuthal moments of the perpendicular force (module docstring)
AZIMUTH_FIELDS = (("n_c2", "n_s2", "n_c2c2", "n_c2s2", "n_s2s2")
                  + tuple(f"perp_{q}_{t}" for q in ("ur", "ut", "up", "uc_r", "uc_t", "uc_p")
                          for t in ("c2", "s2"))
                  + tuple(f"perp_{q}{t}" for q in ("uf", "uc_f") for t in ("", "_c2", "_s2")))
#: per-network scalars (sums over networks; ``sources`` the source samples,
#: ``E_*`` the total energies summed over sources)
SCALAR_FIELDS3 = ("networks", "sources", "l_c", "n_nodes_generated", "n_nodes", "n_segments",
                  "removed_filaments", "removed_segments", "removed_nodes", "backbone_rounds",
                  "n_spins", "G", "K", "nu", "aniso", "G_sq", "nu_sq", "n_free",
                  "E_par", "E_perp", "E_dip")
NSHELL, NSCALAR3, NAZIMUTH = len(SHELL_FIELDS), len(SCALAR_FIELDS3), len(AZIMUTH_FIELDS)


@dataclass(frozen=True)
class Grid3D:
    """``nr`` radial bins over (0, R], ``nt`` bins of ``cos theta`` over [-1, 1]."""

    R: float
    nr: int = 25
    nt: int = 16

    @classmethod
    def of(cls, params):
        return cls(R=float(params["R"]), nr=int(params["nr"]), nt=int(params["nt"]))

    def r_edges(self):
        return np.linspace(0.0, self.R, self.nr + 1)

    def r_centres(self):
        e = self.r_edges()
        return 0.5 * (e[1:] + e[:-1])

    def cos_edges(self):
        return np.linspace(-1.0, 1.0, self.nt + 1)

    def cos_centres(self):
        e = self.cos_edges()
        return 0.5 * (e[1:] + e[:-1])

    def radial_index(self, r):
        return np.minimum((r * (self.nr / self.R)).astype(np.int64), self.nr - 1)

    def cell_index(self, r, c):
        """Flat cell ``ir * nt + ic`` of radii ``r`` (k,) and cosines ``c`` (k,)."""
        ic = np.clip(((c + 1.0) * (0.5 * self.nt)).astype(np.int64), 0, self.nt - 1)
        return self.radial_index(r) * self.nt + ic


def spherical_components(u, xh, e):
    """``(u_r, u_theta, u_phi)`` of vectors ``u`` (..., 3) at unit directions
    ``xh`` (..., 3) about the unit axis ``e`` (..., 3) (module docstring; on the
    axis, ``sin theta = 0``, ``u_theta`` and ``u_phi`` are 0)."""
    c = np.sum(xh * e, axis=-1)
    s = np.sqrt(np.maximum(1.0 - c * c, 0.0))
    inv = np.divide(1.0, s, out=np.zeros_like(s), where=s > 1e-12)
    ur = np.sum(u * xh, axis=-1)
    ut = (c * ur - np.sum(u * e, axis=-1)) * inv
    up = np.sum(u * np.cross(e, xh), axis=-1) * inv
    return ur, ut, up


def azimuth2(xh, e, n):
    """``(cos 2 phi, sin 2 phi)`` of unit directions ``xh`` (..., 3) about the unit
    axis ``e`` (..., 3), ``phi`` measured from the unit vector ``n`` (..., 3)
    normal to ``e`` in the frame ``(n, e x n, e)`` (module docstring); 0 where
    ``sin theta < 1e-6`` (on the axis ``phi`` is undefined)."""
    p = np.sum(xh * n, axis=-1)
    q = np.sum(xh * np.cross(e, n), axis=-1)
    s2 = p * p + q * q
    inv = np.divide(1.0, s2, out=np.zeros_like(s2), where=s2 > 1e-12)
    return (p * p - q * q) * inv, 2.0 * p * q * inv
