"""Figures of the paper from ensemble results files (Head, Levine & MacKintosh 2005).

Every function takes one or several :class:`~femnet.ensemble.analysis.Ensemble`
objects (several = overlaid curves, as in the paper's figures) and a path,
and writes one PNG.  matplotlib is imported lazily, with the Agg backend.

Figure numbers follow the order of the paper's figures:

==  ==============================================  ===============================
 1  single network, log-calibrated arrows           :func:`fig_single_network`
 2  mean field, perpendicular force, circle lam     :func:`fig_mean_field`
 3  mean dipole (quadrupolar) field                 :func:`fig_mean_field` (dipole)
 4  g^(f)_2 vs r                                    :func:`fig_mode`
 5  g^(n)_0 vs r                                    :func:`fig_mode`
 6  ``|g^(f)_2|`` vs r/lambda, log-linear, no wall  :func:`fig_mode_loglin`
 7  g^(r)_0 vs r/R                                  :func:`fig_mode`
 8  g^(r)_0 vs r/R (system sizes)                   :func:`fig_mode`
 9  ``|g^(r)_0|`` vs r/R, log-linear                :func:`fig_mode_loglin`
10  rho_E, parallel force                           :func:`fig_energy_density`
11  rho_E, perpendicular, vs r/l_c and r/lambda     :func:`fig_energy_density_perp`
12  stretching fraction vs r/sqrt(l_c L)            :func:`fig_stretch_fraction`
13  stretching fraction vs r (several lambda)       :func:`fig_stretch_fraction`
14  stretching fraction vs r/R (system sizes)       :func:`fig_stretch_fraction`
15  ``|h^(r)_0|`` (L/l_c)^-2 scaled, log            :func:`fig_mode_loglin`
16  h^(n)_0 (the paper's h^(f)_0)                   :func:`fig_mode`
==  ==============================================  ===============================
"""

import os

import numpy as np

from femnet.plot.figure import as_list, pyplot, save_figure


def _xscale(e, scale):
    return {"r": 1.0, "R": e.R, "lambda": e.lam, "l_c": e.l_c,
            "sqrt_lc_L": np.sqrt(e.l_c * e.params["L"])}[scale]


_XLABEL = {"r": "r / L", "R": "r / R", "lambda": r"r / $\lambda$", "l_c": r"r / $l_c$",
           "sqrt_lc_L": r"r / $\sqrt{l_c L}$"}


def _label_name(name):
    f, m = name.rsplit("_", 1)
    sym = {"g_r": "g^{(r)}", "g_n": "g^{(n)}", "g_f": "g^{(f)}", "h_r": "h^{(r)}",
           "h_n": "h^{(n)}"}[f]
    return f"${sym}_{{{m}}}$"


def fig_single_network(ens, path, index=0, angle=90):
    """Fig. 1: network ``index`` of the ensemble with arrows log-calibrated to ``|u|``
    for a unit force at ``angle`` degrees from n (default perpendicular)."""
    from femnet.ensemble.runner import make_network
    from femnet.frame.response import solve
    from femnet.plot.network import plot_displacement
    e = as_list(ens)[0]
    net = make_network(e.params, index)
    u = solve(net, [("monopole", {"angle": angle})], energies=False)[0].displacement
    plot_displacement(net, u, path, title=f"network {index}: {e.label()}, force at {angle:g} deg to n")
    return path


def fig_mean_field(ens, path, load="perp", min_r=None):
    """Figs 2-3: mean displacement arrows on the Cartesian grid (n along x) with a
    circle of radius lambda; ``load`` is ``"par"``, ``"perp"`` or ``"dipole"``.
    Arrows within ``min_r`` (default 1.5 cells) of the origin are left out, as in the paper."""
    plt = pyplot()
    e = as_list(ens)[0]
    x, G, D, cnt = e.mean_field()
    U = {"par": G[..., :, 0], "perp": G[..., :, 1], "dipole": D}[load]
    X, Y = np.meshgrid(x, x)
    h = x[1] - x[0]
    keep = np.isfinite(U[..., 0]) & (np.hypot(X, Y) > (1.5 * h if min_r is None else min_r))
    keep &= np.hypot(X, Y) < e.R
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.add_patch(plt.Circle((0, 0), e.lam, color="tab:green", alpha=0.3, lw=0))
    ax.add_patch(plt.Circle((0, 0), e.R, fill=False, color="k"))
    ax.quiver(X[keep], Y[keep], U[..., 0][keep], U[..., 1][keep], color="tab:blue",
              angles="xy", pivot="mid")
    ax.plot([-0.1 * e.R, 0.1 * e.R], [0, 0], color="0.3", lw=2)        # the filament n
    f = {"par": (1, 0), "perp": (0, 1), "dipole": (1, 0)}[load]
    ax.annotate("", xy=(0.15 * e.R * f[0], 0.15 * e.R * f[1]), xytext=(0, 0),
                arrowprops=dict(color="tab:red", width=2, headwidth=7))
    ax.set_aspect("equal")
    ax.set_xlim(-1.05 * e.R, 1.05 * e.R)
    ax.set_ylim(-1.05 * e.R, 1.05 * e.R)
    ax.set_title(f"mean {load} response, {e.n_ok} networks\n{e.label()}", fontsize=9)
    return save_figure(fig, path)


def fig_mode(ens, path, names, scale="r", factor=None, wall=False):
    """Mode amplitude(s) with jackknife error bars vs ``r`` scaled by ``scale``
    (``r``, ``R``, ``lambda``, ``l_c``); ``factor(e)`` rescales each curve;
    ``wall=False`` drops bins within lambda of the wall (as the paper does)."""
    plt = pyplot()
    names = [names] if isinstance(names, str) else list(names)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for e in as_list(ens):
        modes = e.modes()
        x = e.r / _xscale(e, scale)
        keep = np.ones_like(x, bool) if wall else e.r <= e.R - e.lam
        k = 1.0 if factor is None else factor(e)
        for name in names:
            v, se = modes[name]
            ax.errorbar(x[keep], k * v[keep], k * se[keep], marker="o", ms=3, capsize=2,
                        label=f"{_label_name(name)} {e.label()}")
    ax.axhline(0, color="0.7", lw=0.8)
    ax.set_xlabel(_XLABEL[scale])
    ax.set_ylabel(", ".join(_label_name(n) for n in names))
    ax.legend(fontsize=7)
    return save_figure(fig, path)


def fig_mode_loglin(ens, path, name, scale="lambda", factor=None, guide=True):
    """``|mode|`` on a log axis vs r (Figs 6, 9, 15) without the wall layer, with the
    fitted ``exp(-r/xi)`` and an ``exp(-r/lambda)`` guide."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for e in as_list(ens):
        v, se = e.modes()[name]
        x = e.r / _xscale(e, scale)
        k = 1.0 if factor is None else factor(e)
        keep = (e.r <= e.R - e.lam) & (np.abs(v) > 0)
        line = ax.errorbar(x[keep], k * np.abs(v[keep]), k * se[keep], marker="o", ms=3,
                           capsize=2, ls="none", label=e.label())
        d = e.decay_lengths(names=(name,))[name]
        if np.isfinite(d["xi"]):
            rr = np.linspace(d["r_min"], d["r_max"], 50)
            sel = (e.r >= d["r_min"]) & (e.r <= d["r_max"])
            a = np.exp(np.mean(np.log(np.abs(v[sel]) + 1e-300) + e.r[sel] / d["xi"]))
            ax.plot(rr / _xscale(e, scale), k * a * np.exp(-rr / d["xi"]),
                    color=line[0].get_color(), lw=1,
                    label=fr"fit $\xi/\lambda$ = {d['xi_over_lambda']:.2f} ± {d['xi_over_lambda_se']:.2f}")
        if guide:
            rr = np.linspace(e.lam, e.R - e.lam, 20)
            i0 = np.argmin(np.abs(e.r - e.lam))
            ax.plot(rr / _xscale(e, scale), k * abs(v[i0]) * np.exp(-(rr - e.r[i0]) / e.lam),
                    ls=":", color="0.4", lw=1)
    ax.set_yscale("log")
    ax.set_xlabel(_XLABEL[scale])
    ax.set_ylabel(f"|{_label_name(name)}|")
    ax.legend(fontsize=7)
    return save_figure(fig, path)


def fig_energy_density(ens, path, load="par", scale="r", normalise=False):
    """Figs 10: rho_E(r) (log axis) for the parallel (or perpendicular) force."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for e in as_list(ens):
        v, se = e.energy()[f"rhoE_{load}"]
        x = e.r / _xscale(e, scale)
        k = 1.0 / v[0] if normalise and v[0] > 0 else 1.0
        ax.errorbar(x, k * v, k * se, marker="o", ms=3, capsize=2, label=e.label())
    ax.set_yscale("log")
    ax.set_xlabel(_XLABEL[scale])
    ax.set_ylabel(rf"$\rho_E$ ({load} force, f = 1)")
    ax.legend(fontsize=7)
    return save_figure(fig, path)


def fig_energy_density_perp(ens, path):
    """Fig. 11: rho_E for perpendicular forces vs r/l_c (collapsed at small r, with
    exp(-r/l_c)) and vs r/lambda."""
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 7))
    for e in as_list(ens):
        v, se = e.energy()["rhoE_perp"]
        k = 1.0 / v[0] if v[0] > 0 else 1.0
        a1.plot(e.r / e.l_c, k * v, "o-", ms=3, label=e.label())
        a2.plot(e.r / e.lam, k * v, "o-", ms=3, label=e.label())
        x0 = e.r[0] / e.l_c
    xx = np.linspace(x0, 10, 50)
    a1.plot(xx, np.exp(-(xx - x0)), "k-", lw=1, label=r"$\exp(-r/l_c)$")
    for a, s in ((a1, "l_c"), (a2, "lambda")):
        a.set_yscale("log")
        a.set_xlabel(_XLABEL[s])
        a.set_ylabel(r"$\rho_E$ (scaled)")
        a.legend(fontsize=7)
    return save_figure(fig, path)


def fig_stretch_fraction(ens, path, load="perp", scale="sqrt_lc_L", plateau=None):
    """Figs 12-14: H_par/(H_par + H_perp) per radial bin vs r scaled by ``scale``.
    ``plateau`` optional dict label -> bulk value drawn as dashed lines."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for e in as_list(ens):
        v, se = e.energy()[f"sfrac_{load}"]
        ax.errorbar(e.r / _xscale(e, scale), v, se, marker="o", ms=3, capsize=2, label=e.label())
    for lab, y in (plateau or {}).items():
        ax.axhline(y, ls="--", lw=1, color="0.4", label=lab)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel(_XLABEL[scale])
    ax.set_ylabel(r"$\mathcal{H}^\parallel / (\mathcal{H}^\parallel + \mathcal{H}^\perp)$"
                  f" ({load} force)")
    ax.legend(fontsize=7)
    return save_figure(fig, path)


def all_figures(ens, outdir, single=True):
    """Write every figure (1-16) for the results in ``ens`` into ``outdir``; returns paths."""
    os.makedirs(outdir, exist_ok=True)
    ens = as_list(ens)
    p = lambda name: os.path.join(outdir, name)  # noqa: E731
    lc2 = lambda e: (e.params["L"] / e.l_c) ** -2  # noqa: E731  (paper scales by (L/l_c)^2)
    out = []
    if single and all(e.problem == "disc" for e in ens):   # a greens file has no disc network to draw
        out.append(fig_single_network(ens, p("fig01_single_network.png")))
    out += [
        fig_mean_field(ens, p("fig02_mean_field_perp.png"), load="perp"),
        fig_mean_field(ens, p("fig02b_mean_field_par.png"), load="par"),
        fig_mean_field(ens, p("fig03_mean_field_dipole.png"), load="dipole"),
        fig_mode(ens, p("fig04_g_f_2.png"), "g_f_2"),
        fig_mode(ens, p("fig05_g_n_0.png"), "g_n_0"),
        fig_mode_loglin(ens, p("fig06_g_f_2_loglin.png"), "g_f_2", scale="lambda"),
        fig_mode(ens, p("fig07_g_r_0.png"), "g_r_0", scale="R", wall=True),
        fig_mode(ens, p("fig08_g_r_0_sizes.png"), "g_r_0", scale="R", wall=True),
        fig_mode_loglin(ens, p("fig09_g_r_0_loglin.png"), "g_r_0", scale="R", guide=False),
        fig_energy_density(ens, p("fig10_rhoE_par.png"), load="par"),
        fig_energy_density_perp(ens, p("fig11_rhoE_perp.png")),
        fig_stretch_fraction(ens, p("fig12_sfrac_perp_sqrt_lcL.png"), scale="sqrt_lc_L"),
        fig_stretch_fraction(ens, p("fig13_sfrac_perp.png"), scale="r"),
        fig_stretch_fraction(ens, p("fig14_sfrac_perp_sizes.png"), scale="R"),
        fig_mode_loglin(ens, p("fig15_h_r_0.png"), "h_r_0", scale="R", factor=lc2, guide=False),
        fig_mode(ens, p("fig16_h_n_0.png"), "h_n_0", scale="R", factor=lc2, wall=True),
        fig_mode(ens, p("modes_g_all.png"), ["g_r_0", "g_r_2", "g_n_0", "g_f_0", "g_f_2"]),
        fig_mode(ens, p("modes_h_all.png"), ["h_r_0", "h_r_2", "h_r_4", "h_n_0", "h_n_2", "h_n_4"]),
    ]
    return out
