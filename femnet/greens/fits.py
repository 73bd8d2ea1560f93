r"""Decay forms fitted to binned profiles, compared by chi^2, jackknife errors.

For a profile ``y(r)`` with jackknife replicates (``reps[0]`` the full data,
``reps[1:]`` leave-one-batch-out, batches of networks, so sources of one
network stay together), over the bins ``lo <= r <= hi`` whose value is at
least ``min_snr`` standard errors from zero and has the majority sign (the
selection of :meth:`femnet.ensemble.analysis.Ensemble.decay_lengths`), three
forms are fitted by weighted least squares of ``log|y|`` with weights
``(y / se)^2`` (the delta-method variance of ``log|y|``, so the weighted sum of
squares is the chi^2 of the fit in ``y`` to leading order):

``exp``        ``A exp(-r / xi)``
``power``      ``A r^-p``
``exp_power``  ``A r^-p exp(-r / xi)``

Each is linear in ``log A`` and its exponents, so the fit is exact linear
algebra.  The same bins and weights are refitted on every replicate for the
parameter errors.  ``chi2`` uses the diagonal errors only; neighbouring bins
share networks and are positively correlated, so ``chi2 / dof`` compares the
forms (lower is better, and ``exp_power`` nests both others) rather than
giving an absolute goodness of fit.  The preferred form is the one with the
lowest Akaike criterion ``chi2 + 2 k`` (``k`` parameters: 2, 2, 3), so the
three-parameter form must earn its extra exponent.
"""

import numpy as np

from femnet.ensemble.analysis import jackknife_se

FORMS = ("exp", "power", "exp_power")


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


def fit_forms(r, reps, lo, hi, min_snr=2.0):
    """Fit the three :data:`FORMS` to replicated data ``reps`` (J, nr) at radii ``r``.

    Returns dict form -> dict(``xi``, ``xi_se``, ``p``, ``p_se`` (nan where the
    form lacks them), ``chi2``, ``dof``, ``chi2_dof``, ``n_bins``, ``coef``: the
    full-data coefficients of :func:`model`, ``aic`` = ``chi2 + 2 k``), plus
    ``"best"``: the form with the lowest ``aic`` (None with < 4 bins) and
    ``"bins"``: the mask used.
    """
    val, se = reps[0], jackknife_se(reps)
    sel = select_bins(r, val, se, lo, hi, min_snr)
    out = {}
    x = r[sel]
    n = int(sel.sum())
    with np.errstate(divide="ignore", invalid="ignore"):
        y = np.log(np.abs(reps[:, sel]))                             # (J, k)
    w = (val[sel] / se[sel]) ** 2
    for form in FORMS:
        A = _design(form, x)
        k = A.shape[1]
        res = dict(xi=np.nan, xi_se=np.nan, p=np.nan, p_se=np.nan, chi2=np.nan, dof=n - k,
                   chi2_dof=np.nan, aic=np.nan, n_bins=n, coef=None)
        if n <= k:
            out[form] = res
            continue
        sw = np.sqrt(w)[:, None]
        coef = np.linalg.lstsq(A * sw, (y * sw[:, 0]).T, rcond=None)[0]   # (k, J)
        chi2 = float(np.sum(w * (y[0] - A @ coef[:, 0]) ** 2))
        res.update(chi2=chi2, chi2_dof=chi2 / (n - k), aic=chi2 + 2 * k, coef=coef[:, 0].tolist())
        if form in ("power", "exp_power"):
            p = -coef[1]
            res.update(p=float(p[0]), p_se=float(jackknife_se(p)))
        if form in ("exp", "exp_power"):
            b = coef[-1]
            with np.errstate(divide="ignore"):
                xi = np.where(b < 0, -1.0 / b, np.inf)
            res.update(xi=float(xi[0]), xi_se=float(jackknife_se(np.where(np.isfinite(xi), xi, np.nan))))
        out[form] = res
    ok = [f for f in FORMS if np.isfinite(out[f]["aic"])]
    out["best"] = min(ok, key=lambda f: out[f]["aic"]) if n >= 4 and ok else None
    out["bins"] = sel
    return out


def model(form, coef, r):
    """``|y|`` of a fitted form at radii ``r`` (``coef`` from :func:`fit_forms`)."""
    return np.exp(_design(form, np.asarray(r, dtype=float)) @ np.asarray(coef))
