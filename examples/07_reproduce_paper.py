"""Reproduce every figure of Head, Levine & MacKintosh (2005) and the numbers
behind each claim (docs/reproduction.md).

    python examples/07_reproduce_paper.py                  # run what is missing, then all figures
    python examples/07_reproduce_paper.py --only fig08     # one figure (runs what it needs)
    python examples/07_reproduce_paper.py --scale 0.0003 --runs /tmp/r --out /tmp/f   # tiny: 2-3
        networks per ensemble, every figure in 30 s (measured on 2 cores)

Ensembles are ordinary ``femnet ensemble`` results files in ``--runs``
(resumable: rerunning continues or does nothing); bulk moduli come from
:mod:`femnet.bulk`.  Figures go to ``--out`` (default docs/figures) with a
``summary.json`` of every number quoted in the report.
"""

import argparse
import json
import os
import sys
import time

import numpy as np

#: name -> (L/l_c, lambda/L, R/L, networks)
RUNS = {
    "R1_Lc29.1_lam0.191": (29.1, 0.191, 1.0, 10000),
    "R1_Lc29.1_lam0.089": (29.1, 0.089, 1.0, 10000),
    "R1_Lc29.1_lam0.412": (29.1, 0.412, 1.0, 10000),
    "R1_Lc20_lam0.191": (20.0, 0.191, 1.0, 10000),
    "R1_Lc15_lam0.191": (15.0, 0.191, 1.0, 10000),
    "R0.5_Lc29.1_lam0.191": (29.1, 0.191, 0.5, 10000),
    "R3_Lc29.1_lam0.191": (29.1, 0.191, 3.0, 1000),
    "R3_Lc29.1_lam0.089": (29.1, 0.089, 3.0, 1000),
    "R3_Lc29.1_lam0.412": (29.1, 0.412, 3.0, 1000),
    "R5_Lc29.1_lam0.191": (29.1, 0.191, 5.0, 300),
    "R2_Lc29.1_lam0.089": (29.1, 0.089, 2.0, 2000),
    "R2_Lc29.1_lam0.191": (29.1, 0.191, 2.0, 2000),
    "R2_Lc29.1_lam0.412": (29.1, 0.412, 2.0, 2000),
}
REF = "R1_Lc29.1_lam0.191"
FIXED_LAM = ["R1_Lc15_lam0.191", "R1_Lc20_lam0.191", REF]
FIXED_LC = ["R1_Lc29.1_lam0.089", REF, "R1_Lc29.1_lam0.412"]
SIZES = ["R0.5_Lc29.1_lam0.191", REF, "R3_Lc29.1_lam0.191", "R5_Lc29.1_lam0.191"]
R3 = ["R3_Lc29.1_lam0.089", "R3_Lc29.1_lam0.191", "R3_Lc29.1_lam0.412"]
#: bulk: L/l_c values, lambda/L values, periodic box side, networks per point
BULK = dict(lcs=(10.0, 20.0, 29.1), lams=(0.02, 0.05, 0.089, 0.191, 0.412, 1.0), box=3.0, n=16)

#: figure -> runs it needs
NEEDS = {
    "fig01": [REF], "fig02": ["R1_Lc29.1_lam0.089", "R1_Lc29.1_lam0.412"], "fig03": [REF],
    "fig04": FIXED_LAM, "fig05": FIXED_LAM, "fig06": FIXED_LAM + FIXED_LC[::2], "fig07": FIXED_LAM,
    "fig08": SIZES, "fig09": R3, "fig10": FIXED_LAM, "fig11": FIXED_LAM, "fig12": FIXED_LAM,
    "fig13": FIXED_LC, "fig14": [REF, "R3_Lc29.1_lam0.191", "R5_Lc29.1_lam0.191"],
    "fig15": FIXED_LAM, "fig16": FIXED_LAM, "fig17": [], "fig18": [], "fig19": [],
    "fig20": [f"R{R}_Lc29.1_lam{lam}" for R in (1, 2, 3) for lam in ("0.089", "0.191", "0.412")],
}


def _save(fig, path):
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_all(names, runs_dir, scale, workers):
    from femnet.ensemble.runner import make_params, run_ensemble
    os.makedirs(runs_dir, exist_ok=True)
    for name in names:
        lc, lam, R, n = RUNS[name]
        n = max(int(round(n * scale)), 2)
        t0 = time.perf_counter()
        run_ensemble(os.path.join(runs_dir, name + ".h5"), n,
                     make_params(lc, R, seed=1, lam=lam), workers=workers)
        print(f"{name}: {n} networks ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)


def load(runs_dir, names):
    from femnet.ensemble.analysis import Ensemble
    return {n: Ensemble.load(os.path.join(runs_dir, n + ".h5")) for n in names}


def bulk_results(out, scale):
    """G, Y, nu and the shear stretching fraction vs lambda/L (cached in out/bulk.json)."""
    path = os.path.join(out, "bulk.json")
    if os.path.exists(path):
        with open(path) as f:
            return json.load(f)
    from femnet.bulk.ensemble import bulk_lambda_scan, summarize
    n = max(int(round(BULK["n"] * min(1.0, 10 * scale))), 2)
    res = {}
    for lc in BULK["lcs"]:
        scan = bulk_lambda_scan(lc, BULK["box"], n, seed=1, lams=BULK["lams"])
        res[str(lc)] = {str(lam): _bulk_summary(summarize(rows)) for lam, rows in scan.items()}
    with open(path, "w") as f:
        json.dump(res, f, indent=1)
    return res


def _bulk_summary(s):
    """``{key: [mean, sem]}`` plus counts, from :func:`femnet.bulk.ensemble.summarize`."""
    out = {k: [s["mean"][k], s["sem"][k]] for k in s["mean"]}
    out.update(n_valid=s["n_valid"], n_total=s["n_total"], status=s["status"])
    return out


def _network_moduli(bulk, lc=29.1, lam=0.191):
    """``(G/G_aff, nu)`` of periodic networks at the reference point."""
    b = bulk[str(lc)][str(lam)]
    return b["G_rel"][0], b["nu"][0]


def figures(only, runs_dir, out, scale):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from femnet.plot import ensemble as pe

    os.makedirs(out, exist_ok=True)
    needed = sorted({r for f in only for r in NEEDS[f]})
    E = load(runs_dir, needed)
    p = lambda name: os.path.join(out, name)  # noqa: E731
    summary = {}
    sel = lambda names: [E[n] for n in names]  # noqa: E731
    bulk = bulk_results(out, scale) if {"fig08", "fig13", "fig17", "fig18"} & set(only) else None

    for fig in only:
        if fig == "fig01":
            pe.fig_single_network(E[REF], p("fig01_single_network.png"))
        elif fig == "fig02":
            pe.fig_mean_field(E["R1_Lc29.1_lam0.089"], p("fig02a_mean_field_lam0.089.png"))
            pe.fig_mean_field(E["R1_Lc29.1_lam0.412"], p("fig02b_mean_field_lam0.412.png"))
        elif fig == "fig03":
            pe.fig_mean_field(E[REF], p("fig03_mean_field_dipole.png"), load="dipole")
        elif fig == "fig04":
            pe.fig_mode(sel(FIXED_LAM), p("fig04_g_f_2.png"), "g_f_2")
        elif fig == "fig05":
            pe.fig_mode(sel(FIXED_LAM), p("fig05_g_n_0.png"), "g_n_0", scale="R")
        elif fig == "fig06":
            runs = FIXED_LAM + FIXED_LC[::2]
            pe.fig_mode_loglin(sel(runs), p("fig06_g_f_2_loglin.png"), "g_f_2", scale="lambda")
        elif fig == "fig07":
            pe.fig_mode(sel(FIXED_LAM), p("fig07_g_r_0.png"), "g_r_0", scale="R", wall=True)
        elif fig == "fig08":
            summary["fig08"] = fig08(sel(SIZES), bulk, p("fig08_g_r_0_sizes_continuum.png"), plt)
        elif fig == "fig09":
            summary["fig09"] = fig09(sel(R3), p("fig09_g_r_0_R3_lambda.png"), plt)
        elif fig == "fig10":
            pe.fig_energy_density(sel(FIXED_LAM), p("fig10_rhoE_par.png"), load="par",
                                  normalise=True)
        elif fig == "fig11":
            pe.fig_energy_density_perp(sel(FIXED_LAM), p("fig11_rhoE_perp.png"))
        elif fig == "fig12":
            pe.fig_stretch_fraction(sel(FIXED_LAM), p("fig12_sfrac_perp_sqrt_lcL.png"))
        elif fig == "fig13":
            plateau = {f"bulk shear, lambda/L = {lam}": bulk["29.1"][str(lam)]["sfrac_shear"][0]
                       for lam in (0.089, 0.191, 0.412)}
            pe.fig_stretch_fraction(sel(FIXED_LC), p("fig13_sfrac_perp_lambda.png"), scale="r",
                                    plateau=plateau)
            summary["fig13_plateau_bulk"] = plateau
        elif fig == "fig14":
            pe.fig_stretch_fraction(sel(NEEDS["fig14"]), p("fig14_sfrac_perp_sizes.png"), scale="R")
        elif fig in ("fig15", "fig16"):
            summary.setdefault("dipole", dipole_figs(sel(FIXED_LAM), bulk_results(out, scale),
                                                     p("fig15_h_r_0.png"), p("fig16_h_f_0.png"), plt))
        elif fig in ("fig17", "fig18"):
            summary["bulk"] = bulk_figs(bulk, p("fig17_Y_over_Yaff.png"), p("fig18_poisson.png"), plt)
        elif fig == "fig20":
            summary["fig20"] = fig20(E, p("fig20_decay_length_vs_R.png"), plt)
        elif fig == "fig19":
            summary["threshold"] = threshold_fig(p("fig19_threshold.png"), scale, plt)
    # numbers for every run used
    for name, e in E.items():
        summary.setdefault("runs", {})[name] = _run_numbers(e)
    spath = p("summary.json")
    old = json.load(open(spath)) if os.path.exists(spath) else {}
    old.update({k: v for k, v in summary.items() if k != "runs"})
    old.setdefault("runs", {}).update(summary.get("runs", {}))
    with open(spath, "w") as f:
        json.dump(old, f, indent=1, default=float)


def _loglin_decay(r, reps, lo, hi):
    """Decay length of replicated positive data (J, nr) over lo <= r <= hi:
    weighted log-linear fit on the full-ensemble row, jackknife error."""
    from femnet.ensemble.analysis import jackknife_se
    val, se = reps[0], jackknife_se(reps)
    sel = (r >= lo) & (r <= hi) & (val > 0) & (se > 0) & (val > 2 * se)
    if sel.sum() < 3:
        return [np.nan, np.nan, int(sel.sum())]
    x = r[sel]
    y = np.log(np.where(reps[:, sel] > 0, reps[:, sel], np.nan))
    w = (val[sel] / se[sel]) ** 2
    xm = np.sum(w * x) / w.sum()
    ym = np.sum(w * y, axis=1) / w.sum()
    slope = np.sum(w * (x - xm) * (y - ym[:, None]), axis=1) / np.sum(w * (x - xm) ** 2)
    xi = -1 / slope
    return [float(xi[0]), float(jackknife_se(xi)), int(sel.sum())]


def _run_numbers(e):
    modes = e.modes()
    en = e.energy()
    dec = e.decay_lengths(names=("g_f_2", "g_f_4", "g_n_0", "g_n_2", "g_r_2", "g_r_4"))
    er = e.energy_replicates()
    rho_decay = {k: _loglin_decay(e.r, er[k], e.lam, e.R - e.lam) for k in ("rhoE_par", "rhoE_perp")}
    rho_near = {k: _loglin_decay(e.r, er[k], 0.0, 4 * e.l_c) for k in ("rhoE_par", "rhoE_perp")}
    return dict(n_ok=e.n_ok, n_done=e.n_done, failures=e.failures, lam=e.lam, l_c=e.l_c, R=e.R,
                rhoE_decay_far=rho_decay, rhoE_decay_near=rho_near,
                decay={k: [v["xi_over_lambda"], v["xi_over_lambda_se"], v["n_bins"]]
                       for k, v in dec.items()},
                r=e.r.tolist(), g_r_0=modes["g_r_0"][0].tolist(), g_r_0_se=modes["g_r_0"][1].tolist(),
                resid_g=modes["resid_g"][0].tolist(), resid_h=modes["resid_h"][0].tolist(),
                sfrac_perp=en["sfrac_perp"][0].tolist(), sfrac_perp_se=en["sfrac_perp"][1].tolist(),
                sfrac_par=en["sfrac_par"][0].tolist(),
                affine={k: [float(a), float(b)] for k, (a, b) in e.affine_check().items()})


def fig08(ens, bulk, path, plt):
    """g_r_0 vs r/R for several R with the continuum curve for the networks'
    own bulk moduli: verified closed form and the printed Appendix."""
    from femnet.continuum.greens import printed_g_modes, verified_g_modes
    G_ratio, nu = _network_moduli(bulk)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    out = {"G_over_Gaff": G_ratio, "nu": nu}
    for e in ens:
        v, se = e.modes()["g_r_0"]
        ax.errorbar(e.r / e.R, v, se, marker="o", ms=3, capsize=2, label=e.label())
    rho = np.linspace(0.03, 1, 200)
    gv = verified_g_modes(rho, 1.0, nu, mu=G_ratio, mu_aff=1.0)[0]
    gp = printed_g_modes(rho, 1.0, nu, mu=G_ratio, mu_aff=1.0)[0]
    gp_half = printed_g_modes(rho, 1.0, 0.5, mu=G_ratio, mu_aff=1.0)[0]
    ax.plot(rho, gv, "k-", label=fr"continuum, verified ($G/G_{{aff}}$={G_ratio:.2f}, $\nu$={nu:.2f})")
    ax.plot(rho, gp, "k--", label=r"continuum, printed Appendix (same moduli)")
    ax.plot(rho, gp_half, "k:", label=r"printed Appendix, $\nu = 1/2$")
    ax.set_ylim(min(0, np.nanmin(gv)) - 0.05, 1.5 * max(np.nanmax([np.nanmax(e.modes()["g_r_0"][0]) for e in ens]), np.nanmax(gv)))
    ax.set_xlabel("r / R")
    ax.set_ylabel(r"$g^{(r)}_0$")
    ax.legend(fontsize=7)
    _save(fig, path)
    for e in ens:
        v, se = e.modes()["g_r_0"]
        x = e.r / e.R
        cont = verified_g_modes(x, 1.0, nu, mu=G_ratio)[0]
        prin = printed_g_modes(x, 1.0, nu, mu=G_ratio)[0]
        mid = (e.r > e.lam) & (e.r < e.R - e.lam)
        out[e.label()] = dict(ratio_to_verified=(v[mid] / cont[mid]).tolist(),
                              ratio_to_printed=(v[mid] / prin[mid]).tolist(), r_over_R=x[mid].tolist())
    return out


def fig09(ens, path, plt):
    """|g_r_0| vs r/R at R = 3L for three lambda, each scaled to 1 at r/R = 0.5."""
    fig, ax = plt.subplots(figsize=(6, 4.5))
    out = {}
    curves = []
    for e in ens:
        v, se = e.modes()["g_r_0"]
        x = e.r / e.R
        k = 1 / np.interp(0.5, x, v)
        ax.errorbar(x, k * v, k * se, marker="o", ms=3, capsize=2, label=e.label())
        curves.append(k * v)
        out[e.label()] = dict(scale=k)
    curves = np.array(curves)
    spread = np.nanmax(np.abs(curves - curves.mean(0)) / np.abs(curves.mean(0)), axis=0)
    out["max_rel_spread_after_scaling"] = spread.tolist()
    out["r_over_R"] = x.tolist()
    ax.set_yscale("log")
    ax.set_xlabel("r / R")
    ax.set_ylabel(r"$g^{(r)}_0$ (scaled to 1 at r/R = 0.5)")
    ax.legend(fontsize=7)
    _save(fig, path)
    return out


def fig20(E, path, plt):
    """Decay lengths of non-continuum modes over [lambda, R - lambda] against R,
    for three lambda: the paper's claim is xi = lambda (dashed lines)."""
    names = ("g_n_0", "g_r_4", "g_f_4", "g_r_2")
    markers = dict(zip(names, "osD^"))
    fig, ax = plt.subplots(figsize=(6, 4.5))
    out = {}
    for color, lam in zip(("tab:blue", "tab:orange", "tab:green"), ("0.089", "0.191", "0.412")):
        runs = [E[f"R{R}_Lc29.1_lam{lam}"] for R in (1, 2, 3)]
        for name in names:
            pts = []
            for e in runs:
                d = e.decay_lengths(names=(name,))[name]
                if np.isfinite(d["xi"]) and np.isfinite(d["xi_se"]) and d["n_bins"] >= 3:
                    pts.append((e.R, d["xi"], d["xi_se"]))
            out[f"lam{lam}_{name}"] = pts
            if pts:
                R, xi, se = np.array(pts).T
                ax.errorbar(R * (1 + 0.02 * names.index(name)), xi, se, color=color,
                            marker=markers[name], ls="-", lw=0.8, ms=4, capsize=2,
                            label=f"{name}, lambda/L = {lam}")
        ax.axhline(float(lam), color=color, ls="--", lw=1)
    ax.set_xlabel("R / L")
    ax.set_ylabel(r"decay length $\xi$ / L over $[\lambda, R-\lambda]$  (dashed: $\lambda$)")
    ax.legend(fontsize=6, ncol=2)
    _save(fig, path)
    return out


def dipole_figs(ens, bulk, path_r, path_f, plt):
    """h_r_0 and h_f_0 (= h_n_0), scaled by (l_c/L)^2 as in the paper, against the
    verified clamped quadrupole and the printed Appendix.  As in the paper the
    dipole magnitude is the one free parameter: fitted on h_r_0 in
    [lambda, R - lambda] for each curve, then used unchanged for h_f_0."""
    from femnet.analysis.modes import fit_amplitude
    from femnet.continuum.greens import printed_h_modes, verified_h_modes
    G_ratio, nu = _network_moduli(bulk)
    out = {"G_over_Gaff": G_ratio, "nu": nu}
    figs = {key: plt.subplots(figsize=(6, 4.5)) for key in ("h_r_0", "h_n_0")}
    for e in ens:
        m = e.modes()
        k = (e.l_c / e.params["L"]) ** 2
        x = e.r / e.R
        mid = (e.r > e.lam) & (e.r < e.R - e.lam)
        model = verified_h_modes(e.r, e.R, nu, mu=G_ratio)
        printed = printed_h_modes(e.r, e.R, nu, mu=G_ratio)
        hr, hr_se = k * m["h_r_0"][0], k * m["h_r_0"][1]
        a, a_se = fit_amplitude(model["h_r_0"][mid], hr[mid], hr_se[mid])
        ap, _ = fit_amplitude(printed["h_r_0"][mid], hr[mid], hr_se[mid])
        rec = dict(amplitude_verified=[float(a), float(a_se)], amplitude_printed=float(ap))
        rr = np.linspace(0.05, 0.98, 200) * e.R
        for key in ("h_r_0", "h_n_0"):
            fig, ax = figs[key]
            v, se = k * m[key][0], k * m[key][1]
            f = np.abs if key == "h_r_0" else (lambda z: z)
            line = ax.errorbar(x, f(v), se, marker="o", ms=3, capsize=2, ls="none", label=e.label())
            c = line[0].get_color()
            ax.plot(rr / e.R, f(a * verified_h_modes(rr, e.R, nu, mu=G_ratio)[key]), "-", color=c, lw=1)
            ax.plot(rr / e.R, f(ap * printed_h_modes(rr, e.R, nu, mu=G_ratio)[key]), "--", color=c, lw=1)
            dev_v = (v - a * model[key])[mid] / se[mid]
            dev_p = (v - ap * printed[key])[mid] / se[mid]
            rec[f"{key}_chi2_per_bin_verified"] = float(np.mean(dev_v ** 2))
            rec[f"{key}_chi2_per_bin_printed"] = float(np.mean(dev_p ** 2))
        out[e.label()] = rec
    for key, path in (("h_r_0", path_r), ("h_n_0", path_f)):
        fig, ax = figs[key]
        ax.plot([], [], "k-", lw=1, label="clamped continuum (verified), magnitude fitted on h_r_0")
        ax.plot([], [], "k--", lw=1, label="printed Appendix, magnitude fitted on h_r_0")
        if key == "h_r_0":
            ax.set_yscale("log")
            ax.set_ylabel(r"$|h^{(r)}_0|\,(l_c/L)^2$")
        else:
            ax.axhline(0, color="0.7", lw=0.8)
            vals = np.concatenate([(e.l_c / e.params["L"]) ** 2 * e.modes()[key][0][1:] for e in ens])
            ax.set_ylim(1.5 * min(vals.min(), 0), 1.5 * max(vals.max(), 0) + 1e-12)
            ax.set_ylabel(r"$h^{(f)}_0\,(l_c/L)^2$  (= our $h^{(n)}_0$)")
        ax.set_xlabel("r / R")
        ax.legend(fontsize=7)
        _save(fig, path)
    return out


def bulk_figs(bulk, path_y, path_nu, plt):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    fig2, ax2 = plt.subplots(figsize=(6, 4.5))
    out = {}
    for lc, rows in bulk.items():
        lams = np.array([float(k) for k in rows])
        y = np.array([rows[k]["Y_rel"] for k in rows])
        nu = np.array([rows[k]["nu"] for k in rows])
        nua = np.array([rows[k]["nu_aff"] for k in rows])
        ax.errorbar(lams, y[:, 0], y[:, 1], marker="o", capsize=2, label=f"L/l_c = {lc}")
        ax2.errorbar(lams, nu[:, 0], nu[:, 1], marker="o", capsize=2, label=f"L/l_c = {lc}")
        ax2.plot(lams, nua[:, 0], "x:", color="0.5")
        out[lc] = dict(lam=lams.tolist(), Y_over_Yaff=y.tolist(), nu=nu.tolist(), nu_aff=nua.tolist())
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\lambda / L$")
    ax.set_ylabel(r"$Y / Y_{aff}$")
    ax.legend(fontsize=8)
    ax2.axhline(0.5, color="k", lw=1, label="1/2 (paper)")
    ax2.axhline(1 / 3, color="k", ls="--", lw=1, label="1/3 (affine, central forces)")
    ax2.set_xscale("log")
    ax2.set_xlabel(r"$\lambda / L$")
    ax2.set_ylabel(r"Poisson ratio $\nu$ (x: affine tensor of the same networks)")
    ax2.set_ylim(0, 0.7)
    ax2.legend(fontsize=8)
    _save(fig, path_y)
    _save(fig2, path_nu)
    return out


def threshold_fig(path, scale, plt):
    import subprocess
    here = os.path.dirname(os.path.abspath(__file__))
    tmp = os.path.join(os.path.dirname(path), "_threshold")
    n = max(int(round(24 * min(1.0, 10 * scale))), 2)
    subprocess.run([sys.executable, os.path.join(here, "06_rigidity_threshold.py"), "-o", tmp,
                    "--n", str(n), "--box", "4"], check=True, capture_output=True)
    import shutil
    pngs = sorted(f for f in os.listdir(tmp) if f.endswith(".png"))
    shutil.copy(os.path.join(tmp, pngs[0]), path)
    csvs = [f for f in os.listdir(tmp) if f.endswith(".csv")]
    txt = open(os.path.join(tmp, csvs[0])).read() if csvs else ""
    shutil.rmtree(tmp)
    return {"csv": txt}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default="runs", help="folder of ensemble results files")
    ap.add_argument("--out", default="docs/figures", help="figure folder")
    ap.add_argument("--only", nargs="*", default=None, help="figures, e.g. fig08 fig13 (default all)")
    ap.add_argument("--scale", type=float, default=1.0, help="fraction of the networks (tests)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--no-run", action="store_true", help="only figures from existing files")
    a = ap.parse_args(argv)
    only = sorted(NEEDS) if not a.only else a.only
    bad = [f for f in only if f not in NEEDS]
    if bad:
        ap.error(f"unknown figures {bad}; choose from {sorted(NEEDS)}")
    t0 = time.perf_counter()
    if not a.no_run:
        run_all(sorted({r for f in only for r in NEEDS[f]}), a.runs, a.scale, a.workers)
    figures(only, a.runs, a.out, a.scale)
    print(f"done in {time.perf_counter() - t0:.0f} s -> {a.out}")


if __name__ == "__main__":
    main()
