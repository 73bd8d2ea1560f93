r"""Decay forms fitted to binned profiles, their window systematics, local decay lengths;
the batch-jackknife standard error (:func:`jackknife_se`) they and the ensembles use.

For a profile ``y(r)`` with jackknife replicates (``reps[0]`` the full data,
``reps[1:]`` leave-one-batch-out, batches of networks, so sources of one
network stay together), over the bins ``lo <= r <= hi`` whose value is at
least ``min_snr`` standard errors from zero and has the majority sign (the
selection of :meth:`femnet.ensemble.analysis.Ensemble.decay_lengths`, which
is the ``exp`` form here), three forms are fitted by weighted least squares
of ``log|y|`` with weights ``(y / se)^2`` (the delta-method variance of
``log|y|``, so the weighted sum of squares is the chi^2 of the fit in ``y``
to leading order):

``exp``        ``A exp(-r / xi)``
``power``      ``A r^-p``
``exp_power``  ``A r^-p exp(-r / xi)``

Each is linear in ``log A`` and its exponents, so the fit is exact linear
algebra.

Errors.  The same bins and weights are refitted on every replicate, and the
error of a fitted length or exponent is the jackknife spread of the *fitted
value* over networks (``xi_se``, ``p_se``): it carries the correlations
between bins (neighbouring bins share networks), which the formal
least-squares error ignores.  ``chi2`` uses the diagonal errors only, so
``chi2 / dof`` compares the forms (lower is better, and ``exp_power`` nests
both others) rather than giving an absolute goodness of fit.  The preferred
form is the one with the lowest Akaike criterion ``chi2 + 2 k`` (``k``
parameters: 2, 2, 3), so the three-parameter form must earn its extra
exponent.

Window systematics.  A profile that is one exponential gives the same ``xi``
in every window; one that is not gives a ``xi`` that moves with the window.
Every fit is repeated over the windows of :func:`fit_windows` (for the
primary window ``[lo, hi]``: ``[lo, hi]``, ``[2 lo, hi]``, ``[lo, 2 hi / 3]``;
with the default ``[lambda, W/4]`` of a greens file these are
``[lambda, W/4]``, ``[2 lambda, W/4]``, ``[lambda, W/6]``), and
``xi_sys`` (``p_sys``) is the largest ``|xi_w - xi_0|`` over the other
windows ``w`` (``xi_0`` the primary window's; NaN if the primary fit fails
or sees no decay, ``inf`` if another window sees none).  Per window the fit also reports
``xi_shift_se``: the jackknife error of ``xi_w - xi_0`` over the same
networks, so a window dependence larger than it is not noise.  For
``A r^-p exp(-r / xi)`` with ``p > 0`` the decay steepens inwards, so
``[2 lo, hi]`` gives a longer and ``[lo, 2 hi / 3]`` a shorter ``xi`` than
``[lo, hi]``.

Local decay length.  :func:`local_decay_lengths` fits the slope of
``log|y|`` in a sliding window of ``width`` around each bin:
``xi(r) = -1 / (d log|y| / dr)``, with jackknife errors; a single
exponential is where it is flat.
"""

import numpy as np

FORMS = ("exp", "power", "exp_power")


def jackknife_se(values):
    """Batch-jackknife standard error (..., ) of a quantity from ``values`` (J, ...):
    ``values[0]`` on the full sums, ``values[1:]`` on the leave-one-batch-out
    sums (:mod:`femnet.ensemble.analysis`); NaN with fewer than two replicates."""
    jk = values[1:]
    nb = len(jk)
    if nb < 2:
        return np.full(values.shape[1:], np.nan)
    with np.errstate(invalid="ignore"):
        return np.sqrt((nb - 1) / nb * np.sum((jk - jk.mean(axis=0)) ** 2, axis=0))


def select_bins(r, val, se, lo, hi, min_snr=2.0):
    """Boolean mask of usable bins (see module docstring)."""
    sel = (r >= lo) & (r <= hi) & np.isfinite(val) & (se > 0) & (np.abs(val) >= min_snr * se)
    if sel.any():
        sgn = np.sign(np.sum(np.sign(val[sel]))) or 1.0
        sel &= np.sign(val) == sgn
    return sel


def _design(form, x):
    one = np.ones_like(x)
    if form == "exp":
        return np.column_stack([one, x])
    if form == "power":
        return np.column_stack([one, np.log(x)])
    return np.column_stack([one, np.log(x), x])


def fit_windows(lo, hi):
    """The documented fit windows around the primary ``[lo, hi]`` (first):
    ``[lo, hi]``, ``[2 lo, hi]``, ``[lo, 2 hi / 3]`` (radii, units of L)."""
    lo, hi = float(lo), float(hi)
    return [(lo, hi), (2.0 * lo, hi), (lo, 2.0 * hi / 3.0)]


def _finite(a):
    return np.where(np.isfinite(a), a, np.nan)


def _fit_window(r, reps, val, se, lo, hi, min_snr, forms):
    """One window: (results per form, replicated parameters per form, mask)."""
    sel = select_bins(r, val, se, lo, hi, min_snr)
    out, par = {}, {}
    x = r[sel]
    n = int(sel.sum())
    with np.errstate(divide="ignore", invalid="ignore"):
        y = np.log(np.abs(reps[:, sel]))                             # (J, k)
    w = (val[sel] / se[sel]) ** 2
    nan = np.full(len(reps), np.nan)
    for form in forms:
        A = _design(form, x)
        k = A.shape[1]
        res = dict(xi=np.nan, xi_se=np.nan, p=np.nan, p_se=np.nan, chi2=np.nan, dof=n - k,
                   chi2_dof=np.nan, aic=np.nan, n_bins=n, coef=None)
        par[form] = dict(xi=nan, p=nan)
        out[form] = res
        if n <= k:
            continue
        sw = np.sqrt(w)[:, None]
        coef = np.linalg.lstsq(A * sw, (y * sw[:, 0]).T, rcond=None)[0]   # (k, J)
        chi2 = float(np.sum(w * (y[0] - A @ coef[:, 0]) ** 2))
        res.update(chi2=chi2, chi2_dof=chi2 / (n - k), aic=chi2 + 2 * k, coef=coef[:, 0].tolist())
        if form in ("power", "exp_power"):
            p = -coef[1]
            par[form]["p"] = p
            res.update(p=float(p[0]), p_se=float(jackknife_se(p)))
        if form in ("exp", "exp_power"):
            b = coef[-1]
            with np.errstate(divide="ignore"):
                xi = np.where(b < 0, -1.0 / b, np.inf)
            par[form]["xi"] = xi
            res.update(xi=float(xi[0]), xi_se=float(jackknife_se(_finite(xi))))
    return out, par, sel


def window_spread(reps_by_window):
    """Systematics of one replicated parameter over windows.

    ``reps_by_window`` (nw, J): the parameter's replicates per window, the
    primary window first.  Returns dict ``by_window`` (nw,) full-data values,
    ``se_by_window`` (nw,) their jackknife errors, ``shift_se`` (nw,) the
    jackknife error of ``value_w - value_0`` (paired over the same networks;
    0 for the primary), and ``sys``: ``max_w |value_w - value_0|`` over the
    other windows whose fit exists (NaN if the primary value is not finite
    or no other window's fit exists; ``inf`` if another window's value is
    infinite).
    """
    v = np.asarray(reps_by_window, dtype=float)
    full = v[:, 0]
    with np.errstate(invalid="ignore"):
        shift = jackknife_se(_finite(v - v[:1]).T).T if v.shape[1] > 1 else np.full(len(v), np.nan)
        d = np.abs(full[1:] - full[0])
    d = d[~np.isnan(d)]
    sys = float(np.max(d)) if np.isfinite(full[0]) and len(d) else np.nan
    return dict(by_window=full.tolist(), se_by_window=[float(jackknife_se(_finite(a))) for a in v],
                shift_se=np.asarray(shift, dtype=float).tolist(), sys=sys)


def fit_forms(r, reps, lo, hi, min_snr=2.0, forms=FORMS):
    """Fit the :data:`FORMS` (or the subset ``forms``) to replicated data
    ``reps`` (J, nr) at radii ``r``, primary window ``[lo, hi]``.

    Returns dict form -> dict(``xi``, ``xi_se``, ``p``, ``p_se`` (nan where the
    form lacks them), ``chi2``, ``dof``, ``chi2_dof``, ``n_bins``, ``coef``: the
    full-data coefficients of :func:`model`, ``aic`` = ``chi2 + 2 k``; all of
    the primary window), plus the window systematics (module docstring):
    ``windows`` (:func:`fit_windows`) and, for each of the form's ``xi`` /
    ``p``, ``<q>_sys``, ``<q>_by_window``, ``<q>_se_by_window``,
    ``<q>_shift_se`` (:func:`window_spread`).  Also ``"best"``: the form with
    the lowest ``aic`` (None with < 4 bins) and ``"bins"``: the primary mask.
    """
    val, se = reps[0], jackknife_se(reps)
    wins = fit_windows(lo, hi)
    fits = [_fit_window(r, reps, val, se, a, b, min_snr, forms) for a, b in wins]
    out, _, sel = fits[0]
    for form in forms:
        res = out[form]
        res["windows"] = [list(w) for w in wins]
        for q in ({"exp": ("xi",), "power": ("p",)}.get(form, ("xi", "p"))):
            spread = window_spread([f[1][form][q] for f in fits])
            res.update({q + "_sys": spread["sys"], q + "_by_window": spread["by_window"],
                        q + "_se_by_window": spread["se_by_window"], q + "_shift_se": spread["shift_se"]})
    ok = [f for f in forms if np.isfinite(out[f]["aic"])]
    out["best"] = min(ok, key=lambda f: out[f]["aic"]) if int(sel.sum()) >= 4 and ok else None
    out["bins"] = sel
    return out


def local_decay_lengths(r, reps, width, min_snr=2.0):
    """Sliding-window decay length ``xi(r) = -1 / (d log|y| / dr)`` at every bin.

    At each bin centre ``r_k`` the slope of ``log|y|`` is fitted by weighted
    least squares (weights ``(y / se)^2``) over the usable bins (finite, at
    least ``min_snr`` SE from zero) with ``|r - r_k| <= width / 2``
    (``width`` in units of ``r``); a window with fewer than 3 usable bins, or
    with usable bins of both signs, gives NaN.  The same bins and weights are
    refitted on every replicate for the jackknife errors.

    Returns dict ``r`` (nr,), ``rate`` = ``-d log|y| / dr`` and ``rate_se``
    (1 / units of r), ``xi`` = ``1 / rate`` (``inf`` where ``rate <= 0``) and
    ``xi_se``, ``n_bins`` per centre.
    """
    r = np.asarray(r, dtype=float)
    val, se = reps[0], jackknife_se(reps)
    with np.errstate(divide="ignore", invalid="ignore"):
        ok = np.isfinite(val) & (se > 0) & (np.abs(val) >= min_snr * se)
        w = np.where(ok, (val / np.where(ok, se, 1.0)) ** 2, 0.0)
        y = np.where(ok, np.log(np.abs(reps)), 0.0)                     # (J, nr)
    near = np.abs(r[:, None] - r[None, :]) <= 0.5 * width * (1 + 1e-12)
    M = near * w[None, :]                                                # (centres, bins)
    use = near & ok[None, :]
    n = use.sum(axis=1)
    pos = (use & (val > 0)[None, :]).sum(axis=1)
    good = (n >= 3) & ((pos == 0) | (pos == n))
    S0, Sx, Sxx = M.sum(axis=1), M @ r, M @ (r * r)
    Sy, Sxy = y @ M.T, (y * r) @ M.T                                     # (J, centres)
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = -(S0 * Sxy - Sx * Sy) / (S0 * Sxx - Sx ** 2)
        rate = np.where(good, rate, np.nan)
        xi = np.where(rate > 0, 1.0 / rate, np.where(np.isnan(rate), np.nan, np.inf))
    return dict(r=r, rate=rate[0], rate_se=jackknife_se(rate), xi=xi[0], xi_se=jackknife_se(_finite(xi)),
                n_bins=n)


def weighted_slope(x, y, se):
    """Slope of ``y`` against ``x`` and its error: weighted least squares of a
    straight line (weights ``1 / se^2``) over the finite points; ``[nan, nan]``
    with fewer than 2."""
    x, y, se = (np.asarray(v, dtype=float) for v in (x, y, se))
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(se) & (se > 0)
    if ok.sum() < 2:
        return [np.nan, np.nan]
    A = np.column_stack([np.ones(ok.sum()), x[ok]])
    W = se[ok] ** -2.0
    cov = np.linalg.inv(A.T @ (A * W[:, None]))
    a = cov @ A.T @ (W * y[ok])
    return [float(a[1]), float(np.sqrt(cov[1, 1]))]


def log_slope(x, y, se):
    """Exponent ``a`` of ``y ~ x^a`` and its error: :func:`weighted_slope` of
    ``ln y`` on ``ln x`` (errors ``se / y``) over the positive points."""
    x, y, se = (np.asarray(v, dtype=float) for v in (x, y, se))
    with np.errstate(divide="ignore", invalid="ignore"):
        pos = (y > 0) & (x > 0)
        return weighted_slope(np.where(pos, np.log(x), np.nan), np.where(pos, np.log(y), np.nan),
                              np.where(pos, se / y, np.nan))


def model(form, coef, r):
    """``|y|`` of a fitted form at radii ``r`` (``coef`` from :func:`fit_forms`)."""
    return np.exp(_design(form, np.asarray(r, dtype=float)) @ np.asarray(coef))
