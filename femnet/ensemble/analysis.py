r"""Derived ensemble quantities with batch-jackknife standard errors.

Normalisation (paper eqs. ``defn_g`` and ``h_modes``): the accumulated
displacements are for a unit force ``f = 1`` (monopole) and a unit motor step
``delta = 1`` (dipole), so ``g = mu_aff * u / f`` and ``h = mu_aff * u / delta``
with ``mu_aff = mu_aff(L, l_c)`` of the *requested* crosslink spacing
``l_c = L / (L/l_c)``.  The paper treats the dipole magnitude ``f`` as a fit
parameter; we report the raw ``h`` for ``delta = 1`` (multiply by
``mu_aff / f`` of your choice, e.g. with
:func:`femnet.analysis.modes.fit_amplitude` against a continuum curve).

Standard errors.  Network ``i`` is summed into batch ``i % B``.  Any derived
quantity ``Q`` (a ratio of sums: mode fits, energy densities, fractions, decay
lengths) is evaluated on the full sums, ``Q``, and on the ``B'`` leave-one-batch-out
sums, ``Q_(b)`` (``B'`` = non-empty batches), and

.. math:: \mathrm{SE}(Q) = \sqrt{\tfrac{B'-1}{B'} \sum_b (Q_{(b)} - \bar Q_{(\cdot)})^2 } .

With fewer than ``B`` networks this is the ordinary delete-one jackknife.
"""

import numpy as np

from femnet.analysis.fits import fit_forms, jackknife_se
from femnet.analysis.modes import fit_dipole, fit_general, fit_monopole
from femnet.ensemble.store import Store

MS = (0, 2, 4)
#: the CSV contract of ``femnet modes --csv`` (each followed by ``<name>_se``)
CSV_FIELDS = ("g_r_0", "g_r_2", "g_r_4", "g_n_0", "g_n_2", "g_n_4", "g_f_0", "g_f_2", "g_f_4",
              "h_r_0", "h_r_2", "h_r_4", "h_n_0", "h_n_2", "h_n_4",
              "rhoE_par", "rhoE_perp", "sfrac_par", "sfrac_perp")
#: modes that vanish in an isotropic continuum (monopole); their decay is fitted
NONCONTINUUM = ("g_f_2", "g_f_4", "g_n_0", "g_n_2", "g_n_4", "g_r_2", "g_r_4")


class Ensemble:
    """Read-only analysis view of a results file (or a :class:`Store`)."""

    def __init__(self, store):
        self.store = store
        self.params = store.params
        self.derived = store.derived
        self.grid = store.grid
        self.n_done = store.n_done
        self.n_ok = store.n_ok
        self.failures = store.failures
        self.mu_aff = store.derived["mu_aff"]
        self.lam = store.derived["lam"]
        self.l_c = store.derived["l_c_target"]
        self.R = store.grid.R
        self.problem = store.problem
        #: outer end of the default fit window: R - lambda in a disc (the wall
        #: layer), W/4 in a periodic box (counter-force and images, docs/greens.md)
        self.fit_r_max = self.R - self.lam if self.problem == "disc" else 0.5 * self.R
        self.path = store.path
        self._batches = np.nonzero(store.scalars[:, 0] > 0)[0]
        self._cache = {}

    @classmethod
    def load(cls, path):
        return cls(Store.load(path))

    @property
    def r(self):
        return self.grid.r_centres()

    def label(self):
        p = self.params
        if self.problem in ("greens", "greens3d"):
            return (f"L/l_c={p['L_over_lc']:g}, lambda/L={self.lam / p['L']:.3g}, "
                    f"periodic W/L={p['box'] / p['L']:g}" + (", 3D" if self.problem == "greens3d" else ""))
        return (f"L/l_c={p['L_over_lc']:g}, lambda/L={self.lam / p['L']:.3g}, "
                f"R/L={p['R'] / p['L']:g}")

    # -- jackknife plumbing ----------------------------------------------
    def replicates(self, name):
        """(1 + B', ...) the full sums then the leave-one-batch-out sums."""
        a = getattr(self.store, name)
        tot = a.sum(axis=0)
        return np.concatenate([tot[None], tot[None] - a[self._batches]], axis=0)

    def _require(self):
        if self.n_ok == 0:
            from femnet.errors import FemnetError
            raise FemnetError(f"{self.path} holds no successful network yet")

    # -- modes -----------------------------------------------------------
    def cell_means(self):
        """Replicated per-cell means ``(J, nr, nt, 6)`` and counts ``(J, nr, nt)``."""
        if "cells" not in self._cache:
            rep = self.replicates("polar")
            cnt = rep[..., 0]
            mean = rep[..., 1:7] / np.where(cnt > 0, cnt, 1.0)[..., None]
            self._cache["cells"] = (mean, cnt)
        return self._cache["cells"]

    def mode_fits(self, ms=MS):
        """Replicated monopole and dipole :class:`~femnet.analysis.modes.ModeFit`."""
        key = ("fits", tuple(ms))
        if key not in self._cache:
            self._require()
            mean, cnt = self.cell_means()
            theta = np.broadcast_to(self.grid.theta_centres(), cnt.shape)
            G = self.mu_aff * mean[..., :4].reshape(mean.shape[:-1] + (2, 2))
            fm = fit_monopole(theta, G, weights=cnt, ms=ms)
            fd = fit_dipole(theta, self.mu_aff * mean[..., 4:6], weights=cnt, ms=ms)
            # a greens run without dipole columns stores NaN there: keep its modes NaN
            missing = np.any(~np.isfinite(mean[..., 4:6]).any(axis=-1) & (cnt > 0), axis=-1)
            for c in fd.coeffs.values():
                c[missing] = np.nan
            fd.residual[missing] = np.nan
            self._cache[key] = (fm, fd)
        return self._cache[key]

    def mode_replicates(self, ms=MS):
        """dict ``"g_r_0"`` ... -> (J, nr) replicated mode values, plus residuals."""
        fm, fd = self.mode_fits(ms)
        out = {}
        for fit in (fm, fd):
            for name, c in fit.coeffs.items():
                for k, m in enumerate(fit.ms):
                    out[f"{name}_{m}"] = c[..., k]
        out["resid_g"] = fm.residual
        out["resid_h"] = fd.residual
        return out

    def modes(self, ms=MS):
        """dict name -> (value (nr,), se (nr,)) for every mode and the residuals.

        ``resid_g`` / ``resid_h`` are the weighted relative norms of the part
        of the mean tensor that the paper's ansatz cannot represent
        (:attr:`~femnet.analysis.modes.ModeFit.residual`).
        """
        return {k: (v[0], jackknife_se(v)) for k, v in self.mode_replicates(ms).items()}

    def general_modes(self, m_max=4):
        """Full Fourier fit of every mean component per radial bin.

        Returns ``{"cos": (value, se), "sin": (value, se)}``, arrays of shape
        ``(nr, 6, m_max + 1)`` over components ``(G00, G01, G10, G11, D0, D1)``
        (scaled by ``mu_aff``): the test that odd ``m`` and all sine terms
        vanish within their errors.
        """
        self._require()
        mean, cnt = self.cell_means()
        theta = np.broadcast_to(self.grid.theta_centres(), cnt.shape)
        fg = fit_general(theta, self.mu_aff * mean, weights=cnt, m_max=m_max)
        return {k: (v[0], jackknife_se(v)) for k, v in fg.items()}

    # -- energy ----------------------------------------------------------
    def energy_replicates(self):
        rep = self.replicates("energy")                    # (J, nr, 6)
        nets = self.replicates("scalars")[:, 0]           # (J,)
        area = self.grid.annulus_areas()
        with np.errstate(invalid="ignore", divide="ignore"):
            par = rep[..., 0] + rep[..., 1]
            perp = rep[..., 2] + rep[..., 3]
            dip = rep[..., 4] + rep[..., 5]
            norm = nets[:, None] * area
            return {"rhoE_par": par / norm, "rhoE_perp": perp / norm, "rhoE_dip": dip / norm,
                    "sfrac_par": rep[..., 0] / par, "sfrac_perp": rep[..., 2] / perp,
                    "sfrac_dip": rep[..., 4] / dip}

    def energy(self):
        """rho_E(r) (energy per area per network, f = 1) and the stretching
        fraction ``H_par / (H_par + H_perp)`` per radial bin, parallel and
        perpendicular force (and the dipole): name -> (value, se)."""
        self._require()
        return {k: (v[0], jackknife_se(v)) for k, v in self.energy_replicates().items()}

    # -- decay lengths -----------------------------------------------------
    def decay_lengths(self, names=NONCONTINUUM, r_min=None, r_max=None, ms=MS, min_snr=2.0):
        """Fit ``A exp(-r/xi)`` to modes between the near field and the wall layer.

        Weighted least squares of ``log|g|`` against ``r`` (weights
        ``(g/se)^2``, the delta-method variance of ``log|g|``) over the bins
        with ``r_min <= r <= r_max`` (default ``[lambda, R - lambda]``, for a
        greens file ``[lambda, W/4]``), whose
        value is at least ``min_snr`` standard errors from zero and has the
        sign of the majority: the ``exp`` form of
        :func:`femnet.analysis.fits.fit_forms`.  The same bins are refitted on
        every jackknife replicate, and ``xi_se`` is the jackknife error of the
        fitted ``xi`` over networks.  The fit is repeated over the windows of
        :func:`femnet.analysis.fits.fit_windows` (``[r_min, r_max]``,
        ``[2 r_min, r_max]``, ``[r_min, 2 r_max / 3]``): ``xi_sys`` is the
        largest ``|xi_w - xi|`` over the other two (lengths in units of L).

        Returns name -> dict(xi, xi_se, xi_sys, xi_over_lambda, xi_over_lambda_se,
        xi_over_lambda_sys, n_bins, r_min, r_max, windows, xi_by_window,
        xi_se_by_window, xi_shift_se, failed_windows): ``failed_windows`` the
        other windows without a fit (too few bins above ``min_snr``), which
        ``xi_sys`` therefore leaves out.
        """
        reps = self.mode_replicates(ms)
        lo = self.lam if r_min is None else float(r_min)
        hi = self.fit_r_max if r_max is None else float(r_max)
        keys = ("windows", "xi_by_window", "xi_se_by_window", "xi_shift_se")
        out = {}
        for name in names:
            f = fit_forms(self.r, reps[name], lo, hi, min_snr, forms=("exp",))["exp"]
            out[name] = dict(
                xi=f["xi"], xi_se=f["xi_se"], xi_sys=f["xi_sys"], xi_over_lambda=f["xi"] / self.lam,
                xi_over_lambda_se=f["xi_se"] / self.lam, xi_over_lambda_sys=f["xi_sys"] / self.lam,
                n_bins=f["n_bins"], r_min=lo, r_max=hi, **{k: f[k] for k in keys},
                failed_windows=[w for w, x in zip(f["windows"][1:], f["xi_by_window"][1:]) if x != x])
        return out

    # -- mean fields, affine check -------------------------------------------
    def mean_field(self):
        """Mean n-frame fields on the Cartesian grid (Figs 2-3).

        Returns ``(x, G, D, count)``: cell centres ``x`` (nc,), ``G[iy, ix, i, j]``
        = ``mu_aff`` times the mean displacement component ``i`` for a unit force
        along ``j`` (0: along n, 1: perpendicular), ``D[iy, ix, i]`` the same
        for the dipole, NaN in empty cells.
        """
        c = self.store.cart
        cnt = c[..., 0]
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = self.mu_aff * c[..., 1:] / cnt[..., None]
        G = mean[..., :4].reshape(cnt.shape + (2, 2))
        return self.grid.cart_centres(), G, mean[..., 4:6], cnt

    def affine_check(self):
        """Ensemble-averaged exact affine moduli vs the closed-form ``mu_aff``.

        ``C_in`` uses the segments with midpoints within ``R/2`` (away from the
        wall, where segments that would dangle are kept because they end on
        the wall), ``C_disc`` the whole disc.  Returns dict of (value, se).
        """
        from femnet.analysis.affine import isotropic_moduli
        from femnet.ensemble.grid import SCALAR_FIELDS
        self._require()
        rep = self.replicates("scalars")
        nets = rep[:, 0]
        idx = {k: i for i, k in enumerate(SCALAR_FIELDS)}
        out = {"mu_aff_formula": (self.mu_aff, 0.0)}
        for which in ("in", "disc"):
            cols = [idx[f"C_{which}_{i}{j}"] for i in range(3) for j in range(3)]
            C = (rep[:, cols] / nets[:, None]).reshape(-1, 3, 3)
            G, B, Y, nu = isotropic_moduli(C)
            out[f"G_{which}"] = (G[0], jackknife_se(G))
            out[f"C66_{which}"] = (C[0, 2, 2], jackknife_se(C[:, 2, 2]))
            out[f"B_{which}"] = (B[0], jackknife_se(B))
        lc = rep[:, idx["l_c"]] / nets
        out["l_c_measured"] = (lc[0], jackknife_se(lc))
        return out

    # -- tables ----------------------------------------------------------------
    def table(self, ms=MS):
        """dict column -> (nr,) with ``r``, every CSV field and its ``_se``."""
        modes = self.modes(ms)
        en = self.energy()
        cols = {"r": self.r}
        for name in CSV_FIELDS + ("resid_g", "resid_h"):
            v, s = modes[name] if name in modes else en[name]
            cols[name] = v
            cols[name + "_se"] = s
        return cols

    def summary(self):
        """JSON-ready dict: parameters, counts, failures, affine check, decay lengths."""
        aff = self.affine_check() if self.n_ok else {}
        return dict(path=self.path, params=self.params, derived=self.derived,
                    n_done=self.n_done, n_ok=self.n_ok, failures=self.failures,
                    femnet_version=self.store.femnet_version,
                    affine={k: [float(a), float(b)] for k, (a, b) in aff.items()},
                    decay_lengths=self.decay_lengths() if self.n_ok else {})
