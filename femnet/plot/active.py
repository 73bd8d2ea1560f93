"""Figures of ``femnet active`` files: A per load kind (files overlaid) and its distribution;
for runs beyond the linear regime A against the force level and the buckled segments per
radial shell."""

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


def amplification_curves(stores, path):
    """Mean A = tr D / tr P (± network-to-network standard error) against the force level,
    one panel per load kind, contractile (solid) and extensile (dashed), files in colour;
    the number of buckled segments below (mean)."""
    from femnet.active.store import COLUMNS
    plt = pyplot()
    kinds = list(dict.fromkeys(k for s in stores for k in s.params["kinds"]))
    fig, axes = plt.subplots(2, len(kinds), figsize=(4.4 * len(kinds), 5.6), squeeze=False, sharex=True)
    for j, s in enumerate(stores):
        t = s.summary()
        for k, kind in enumerate(s.params["kinds"]):
            col = kinds.index(kind)
            for sign, ls in ((0, "-"), (1, "--")):
                sel = (t[:, 0] == k) & (t[:, 1] == sign) & (t[:, COLUMNS.index("n")] > 0)
                F, A, se = t[sel, 2], t[sel, COLUMNS.index("A")], t[sel, COLUMNS.index("A_se")]
                axes[0, col].errorbar(F, A, np.nan_to_num(se), fmt="o" + ls, ms=3, color=f"C{j}", capsize=2,
                                      label=f"{s.params['signs'][sign]}, {_lam_label(s)}, {s.params['path']}")
                axes[1, col].plot(F, t[sel, COLUMNS.index("n_buckled")], "o" + ls, ms=3, color=f"C{j}")
    for col, kind in enumerate(kinds):
        ax = axes[0, col]
        ax.set_xscale("log")
        ax.set_yscale("symlog", linthresh=1.0)
        for y in (0.0, 1.0):
            ax.axhline(y, color="0.6", lw=0.8, ls=":")
        ax.set_title(kind, fontsize=9)
        axes[1, col].set_xlabel("force level F l_c^2 / kappa")
    axes[0, 0].set_ylabel("A = tr D / tr P (symlog)")
    axes[1, 0].set_ylabel("buckled segments (mean)")
    axes[0, 0].legend(fontsize=5)
    return save_figure(fig, path)


def buckled_shells(stores, path, sign=0):
    """The fraction of segments buckled per radial shell about the load, at each force
    level where any buckled (colours from low to high level), one panel per file and kind."""
    plt = pyplot()
    panels = [(s, k) for s in stores for k in range(len(s.params["kinds"]))]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.0), squeeze=False)
    for ax, (s, k) in zip(axes[0], panels):
        a = s.arrays()
        ok = np.array([x == "ok" for x in a["status"]], bool)
        shells = np.nansum(a["shells"][ok, k], axis=0)
        rmax = s.params["R"] if s.params["geometry"] == "disc" else 0.5 * s.params["box"]
        B = s.params["radial_bins"]
        r = (np.arange(B) + 0.5) / B * rmax / s.params["L"]
        levels = s.params["levels"]
        cmap = plt.get_cmap("viridis")
        for f, level in enumerate(levels):
            counts = np.nansum(a["radial"][ok, k, sign, f], axis=0)
            if counts.sum() > 0:
                ax.plot(r, counts / np.maximum(shells, 1), "o-", ms=3, color=cmap(f / max(len(levels) - 1, 1)),
                        label=f"F = {level:.3g}")
        ax.set_yscale("log")
        ax.set_xlabel("distance from the load / L")
        ax.set_title(f"{s.params['kinds'][k]}, {s.params['signs'][sign]}, {s.params['path']}\n{_lam_label(s)}",
                     fontsize=7)
    axes[0, 0].set_ylabel("fraction of segments buckled")
    if axes[0, 0].get_legend_handles_labels()[0]:  # no level buckled anything: no legend
        axes[0, 0].legend(fontsize=5)
    return save_figure(fig, path)


def all_figures_active(stores, outdir):
    """The figures of ``stores`` (:class:`~femnet.active.store.ActiveStore`) in ``outdir``:
    A per kind and its distribution, and for runs beyond the linear regime A against the
    force level and the buckled segments per shell."""
    os.makedirs(outdir, exist_ok=True)
    out = [amplification_by_kind(stores, os.path.join(outdir, "active_A_by_kind.png")),
           amplification_histograms(stores, os.path.join(outdir, "active_A_histograms.png"))]
    nonlinear = [s for s in stores if s.params.get("solve") == "nonlinear"]
    if nonlinear:
        out += [amplification_curves(nonlinear, os.path.join(outdir, "active_A_of_F.png")),
                buckled_shells(nonlinear, os.path.join(outdir, "active_buckled_shells.png"))]
    return out
