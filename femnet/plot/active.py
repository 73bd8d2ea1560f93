"""Figures of ``femnet active`` files: A per load kind (files overlaid) and its distribution."""

import os

import numpy as np

from femnet.plot.figure import pyplot, save_figure


def _lam_label(store):
    from femnet.ensemble.store import derived_constants
    p = store.params
    lam = derived_constants(dict(p, R=p["R"] or p["box"]))["lam"]
    geo = "disc" if p["geometry"] == "disc" else "box"
    return f"lambda/L = {lam / p['L']:.3g}, L/l_c = {p['L_over_lc']:g} ({geo}, n = {store.n_ok})"


def amplification_by_kind(stores, path, level=0, sign=0):
    """Mean A = tr D / tr P (± network-to-network standard error) and its median per
    load kind, one series per file, at force level ``level`` and ``sign`` (indices)."""
    from femnet.active.store import COLUMNS
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    kinds = list(dict.fromkeys(k for s in stores for k in s.params["kinds"]))
    for j, s in enumerate(stores):
        t = s.summary()
        sel = (t[:, 1] == sign) & (t[:, 2] == s.params["levels"][level])
        x = np.array([kinds.index(s.params["kinds"][int(k)]) for k in t[sel, 0]]) + 0.12 * (j - 0.5 * (len(stores) - 1))
        c = f"C{j}"
        ax.errorbar(x, t[sel, COLUMNS.index("A")], t[sel, COLUMNS.index("A_se")], fmt="o", color=c,
                    capsize=3, label=_lam_label(s))
        ax.plot(x, t[sel, COLUMNS.index("A_median")], "_", color=c, ms=14, mew=2)
    ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
    ax.text(len(kinds) - 0.6, 1.02, "homogeneous continuum", color="0.4", fontsize=8, ha="right",
            va="bottom")
    ax.set_xticks(range(len(kinds)), kinds)
    ax.set_ylabel("A = tr D / tr P   (dots: mean ± se, bars: median)")
    ax.set_title(f"{stores[0].params['signs'][sign]} loads, linear regime", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    return save_figure(fig, path)


def amplification_histograms(stores, path, level=0, sign=0):
    """Distribution over networks of A per load kind, one panel per kind, files overlaid."""
    from femnet.analysis.active import MEASURES
    plt = pyplot()
    kinds = list(dict.fromkeys(k for s in stores for k in s.params["kinds"]))
    fig, axes = plt.subplots(1, len(kinds), figsize=(3.0 * len(kinds), 2.8), squeeze=False)
    for ax, kind in zip(axes[0], kinds):
        vals = {}
        for j, s in enumerate(stores):
            if kind in s.params["kinds"]:
                v = s.arrays()["values"][:, s.params["kinds"].index(kind), sign, level, MEASURES.index("A")]
                vals[j] = v[np.isfinite(v)]
        pooled = np.concatenate(list(vals.values()))
        lo, hi = np.percentile(pooled, [2, 98]) if len(pooled) else (0.0, 1.0)
        bins = np.linspace(lo, hi, 41)
        for j, v in vals.items():
            ax.hist(np.clip(v, lo, hi), bins=bins, histtype="step", color=f"C{j}",
                    weights=np.full(len(v), 1.0 / max(len(v), 1)), label=_lam_label(stores[j]))
        ax.axvline(1.0, color="0.5", lw=0.8, ls="--")
        ax.set_title(kind, fontsize=9)
        ax.set_xlabel("A (pooled 2-98 % range; the rest at the ends)", fontsize=7)
    axes[0, 0].set_ylabel("fraction of networks")
    axes[0, 0].legend(fontsize=5)
    return save_figure(fig, path)


def all_figures_active(stores, outdir):
    """Both figures of ``stores`` (:class:`~femnet.active.store.ActiveStore`) in ``outdir``."""
    os.makedirs(outdir, exist_ok=True)
    return [amplification_by_kind(stores, os.path.join(outdir, "active_A_by_kind.png")),
            amplification_histograms(stores, os.path.join(outdir, "active_A_histograms.png"))]
