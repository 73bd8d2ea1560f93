"""The wall-free Green's function (issue 11): periodic runs, fitted decay forms,
the periodic continuum reference, and the disc comparison (docs/reproduction.md,
claims 1, 2 and 4; docs/greens.md).

    python examples/10_greens_function.py                     # run what is missing, then figures
    python examples/10_greens_function.py --no-run            # figures from existing runs
    python examples/10_greens_function.py --networks 2 --sources 4 --box 2.5 --runs /tmp/g --out /tmp/f  # tiny

Runs are ordinary command lines, resumable (rerunning continues or does nothing):

    femnet bulk --L-over-lc X --lambda-over-L Y --box W -n 8 --seed 1 --min-segment 1e-3 -o runs/greens/bulk_TAG.txt
    femnet greens --L-over-lc X --lambda-over-L Y --box W -n N --sources S --seed 1 --no-dipole -o runs/greens/TAG.h5

(the bulk moduli are those of networks 0..7 of the greens run: same generator,
seeds, contraction threshold).  The committed numbers come from runs with
cholespy (then the default; the files record the solver, and resuming them
keeps it); new runs use cvxopt's CHOLMOD and agree to rounding.  Figures go to ``--out`` (default docs/figures)
with ``greens_summary.json``; the disc numbers come from that directory's
``summary.json`` (examples/07_reproduce_paper.py).
"""

import argparse
import importlib.util
import json
import os
import subprocess
import sys

import numpy as np

#: (L/l_c, lambda/L) of the issue
POINTS = [(29.1, 0.089), (29.1, 0.191), (29.1, 0.412), (15.0, 0.191), (20.0, 0.191)]
MODES = ("g_f_2", "g_f_4", "g_n_0", "g_n_2", "g_r_2", "g_r_4")
ENERGY = ("rhoE_par", "rhoE_perp")
HERE = os.path.dirname(os.path.abspath(__file__))


def tag(lc, lam, box):
    return f"W{box:g}_Lc{lc:g}_lam{lam:g}"


def femnet(*args):
    env = dict(os.environ, PYTHONPATH=os.path.dirname(HERE) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    subprocess.run([sys.executable, "-m", "femnet", *map(str, args)], check=True, env=env)


def run_point(lc, lam, a):
    t = tag(lc, lam, a.box)
    bulk = os.path.join(a.runs, f"bulk_{t}.txt")
    if not os.path.exists(bulk):
        femnet("bulk", "--L-over-lc", lc, "--lambda-over-L", lam, "--box", a.box, "-n", a.bulk,
               "--seed", 1, "--min-segment", 1e-3, "-o", bulk)
    femnet("greens", "--L-over-lc", lc, "--lambda-over-L", lam, "--box", a.box, "-n", a.networks,
           "--sources", a.sources, "--seed", 1, "--no-dipole", "--workers", a.workers, "-q",
           "-o", os.path.join(a.runs, f"{t}.h5"))


def read_bulk(path):
    """(G mean, G sem, nu mean, nu sem, n) from a ``femnet bulk -o`` table."""
    rows = [ln.strip().split(",") for ln in open(path) if not ln.startswith("#")]
    head = rows[0]
    get = {r[0]: r for r in rows[1:]}
    iG, inu = head.index("G"), head.index("nu")
    n = int(get["mean"][-1].split("=")[1])
    return (float(get["mean"][iG]), float(get["sem"][iG]), float(get["mean"][inu]),
            float(get["sem"][inu]), n)


def _example07():
    spec = importlib.util.spec_from_file_location("reproduce07", os.path.join(HERE, "07_reproduce_paper.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def analyse(e, bulk):
    """Numbers of one greens run: fitted forms, decay lengths, continuum, near field."""
    from femnet.continuum.periodic import kelvin, periodic_energy_density, periodic_g_modes
    from femnet.analysis.fits import fit_forms
    ex07 = _example07()
    lo, hi = e.lam, e.fit_r_max
    reps = e.mode_replicates()
    er = e.energy_replicates()
    fits = {k: fit_forms(e.r, reps[k], lo, hi) for k in MODES}
    fits.update({k: fit_forms(e.r, er[k], lo, hi) for k in ENERGY})
    dec = e.decay_lengths(names=MODES)
    G, G_se, nu, nu_se, nb = bulk
    box = float(e.params["box"])
    cont = periodic_g_modes(e.r, box, nu, mu=G, mu_aff=e.mu_aff, ms=(0, 2, 4))
    kel = kelvin(np.column_stack([e.r, 0 * e.r]), nu, mu=G)       # along x: g_f_0 = G_yy
    rho_c = periodic_energy_density(e.r, box, nu, mu=G)
    en = e.energy()
    modes = e.modes()
    win = (e.r >= lo) & (e.r <= hi)
    ratio = {k: (modes[k][0][win] / cont[k][win]).tolist() for k in ("g_r_0", "g_f_0")}
    ratio.update({k: (en[k][0][win] / rho_c[win]).tolist() for k in ENERGY})
    return dict(
        label=e.label(), L_over_lc=float(e.params["L_over_lc"]), n_done=e.n_done, n_ok=e.n_ok, failures=e.failures,
        sources=int(e.store.scalars[:, 0].sum()), lam=e.lam, l_c=e.l_c, box=box,
        window=[lo, hi], mu_aff=e.mu_aff, G=G, G_se=G_se, nu=nu, nu_se=nu_se, n_bulk=nb,
        fits=fits, decay={k: [v["xi"], v["xi_se"], v["n_bins"]] for k, v in dec.items()},
        rhoE_decay_near={k: ex07._loglin_decay(e.r, er[k], 0.0, 4 * e.l_c) for k in ENERGY},
        r=e.r.tolist(), g_r_0=modes["g_r_0"][0].tolist(), g_r_0_se=modes["g_r_0"][1].tolist(),
        g_f_0=modes["g_f_0"][0].tolist(), g_f_0_se=modes["g_f_0"][1].tolist(),
        cont_g_r_0=cont["g_r_0"].tolist(), cont_g_f_0=cont["g_f_0"].tolist(),
        kelvin_g_r_0=(e.mu_aff * (kel[:, 0, 0] - kel[:, 1, 1])).tolist(),
        rhoE_continuum=rho_c.tolist(),
        **{k: en[k][0].tolist() for k in ENERGY}, **{k + "_se": en[k][1].tolist() for k in ENERGY},
        ratio_to_continuum=ratio,
        ratio_median={k: float(np.median(v)) if v else np.nan for k, v in ratio.items()})


def scaling(s):
    """How the exponential decay length moves: xi ~ lambda^alpha at L/l_c = 29.1
    (lambda = xi predicts alpha = 1; L or sqrt(l_c L): 0) and xi ~ l_c^beta at
    lambda/L = 0.191 (sqrt(l_c L) predicts beta = 1/2; lambda or L: 0)."""
    from femnet.analysis.fits import log_slope
    out = {}
    lam_pts = [v for v in s.values() if v["L_over_lc"] == 29.1]
    lc_pts = [v for v in s.values() if abs(v["lam"] - 0.191) < 1e-9]
    for name in MODES + ENERGY:
        def arr(pts, key):
            f = [v["fits"][name]["exp"] for v in pts]
            ok = [x["n_bins"] >= 3 for x in f]
            return (np.array([v[key] for v, o in zip(pts, ok) if o]),
                    np.array([x["xi"] for x, o in zip(f, ok) if o]),
                    np.array([x["xi_se"] for x, o in zip(f, ok) if o]))
        out[name] = dict(alpha_lambda=log_slope(*arr(lam_pts, "lam")) if len(lam_pts) > 1 else None,
                         beta_lc=log_slope(*arr(lc_pts, "l_c")) if len(lc_pts) > 1 else None)
    return out


def near_field(s, disc):
    """g_r_0 for r < lambda, periodic against the disc (R = L) of the same parameters."""
    out = {}
    for k, v in s.items():
        d = disc.get(f"R1_Lc{v['L_over_lc']:g}_lam{v['lam']:g}")
        if d is None:
            continue
        r = np.array(v["r"])
        near = r < v["lam"]
        rd = np.array(d["r"])
        gd = np.interp(r[near], rd, d["g_r_0"])
        out[k] = dict(r=r[near].tolist(), periodic=np.array(v["g_r_0"])[near].tolist(),
                      periodic_se=np.array(v["g_r_0_se"])[near].tolist(), disc_R1=gd.tolist(),
                      ratio=(np.array(v["g_r_0"])[near] / gd).tolist(),
                      rhoE_near_xi_over_lc=[v["rhoE_decay_near"][q][0] / v["l_c"] for q in ENERGY],
                      disc_rhoE_near_xi_over_lc=[d["rhoE_decay_near"][q][0] / d["l_c"] for q in ENERGY])
    return out


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def fig_xi(s, disc, path, plt):
    """xi against lambda for each mode, disc (R = L, 2L, 3L) and periodic side by
    side, and the periodic xi against sqrt(l_c L) at fixed lambda."""
    names = ("g_n_0", "g_r_4", "g_f_4", "g_r_2", "g_f_2", "g_n_2")
    fig, axs = plt.subplots(1, 3, figsize=(15, 4.6), sharey=True)
    lams = np.array([0.089, 0.191, 0.412])
    for R, ls in ((1, ":"), (2, "--"), (3, "-")):
        for j, name in enumerate(names):
            pts = []
            for lam in lams:
                d = disc.get(f"R{R}_Lc29.1_lam{lam:g}")
                if d and d["decay"][name][2] >= 3 and np.isfinite(d["decay"][name][1]):
                    pts.append((lam, d["decay"][name][0] * lam, d["decay"][name][1] * lam))
            if pts:
                x, y, e = np.array(pts).T
                axs[0].errorbar(x * (1 + 0.015 * j), y, e, ls=ls, marker="o", ms=3, capsize=2,
                                color=f"C{j}", label=f"{name}, R = {R}L" if R == 3 else None)

    def periodic(ax, pick, key, dx):
        for j, name in enumerate(names):
            pts = [(dx(v), f["xi"], f["xi_se"]) for v in s.values() if pick(v)
                   for f in [v["fits"][name]["exp"]] if f["n_bins"] >= 3 and np.isfinite(f["xi_se"])]
            if pts:
                x, y, e = np.array(sorted(pts)).T
                ax.errorbar(x * (1 + 0.015 * j), y, e, marker="s", ms=4, capsize=2, color=f"C{j}",
                            label=name)
    periodic(axs[1], lambda v: v["L_over_lc"] == 29.1, "lam", lambda v: v["lam"])
    periodic(axs[2], lambda v: abs(v["lam"] - 0.191) < 1e-9, "l_c", lambda v: np.sqrt(v["l_c"]))
    W = next(iter(s.values()))["box"]
    for ax, title in zip(axs[:2], ("disc, window [lambda, R - lambda] (dotted L, dashed 2L, solid 3L)",
                                   f"periodic W = {W:g} L, window [lambda, W/4]")):
        ax.plot(lams, lams, "k--", lw=1, label=r"$\xi = \lambda$")
        ax.set_xlabel(r"$\lambda / L$  (L/l_c = 29.1)")
        ax.set_title(title, fontsize=8)
    sq = np.array([np.sqrt(1 / 29.1), np.sqrt(1 / 15)])
    axs[2].plot(sq, 1.7 * sq, "k:", lw=1, label=r"$\xi = 1.7\sqrt{l_c L}$")
    axs[2].axhline(0.191, color="k", ls="--", lw=1, label=r"$\xi = \lambda$")
    axs[2].set_xlabel(r"$\sqrt{l_c L}$ / L  (lambda/L = 0.191; L/l_c = 29.1, 20, 15)")
    axs[2].set_title(f"periodic W = {W:g} L, fixed lambda", fontsize=8)
    for ax in axs:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.legend(fontsize=6, ncol=2)
    axs[0].set_ylabel(r"exponential decay length $\xi / L$")
    _save(fig, path)


def fig_profiles(E, s, path, plt):
    """|mode| against r, log-linear, for the three lambda at L/l_c = 29.1, with fits."""
    from femnet.analysis.fits import model
    names = ("g_n_0", "g_r_4", "g_f_4", "g_r_2")
    fig, axs = plt.subplots(1, len(names), figsize=(14, 3.8))
    for ax, name in zip(axs, names):
        for c, (k, e) in enumerate((k, e) for k, e in E.items() if e.params["L_over_lc"] == 29.1):
            v, se = e.modes()[name]
            ax.errorbar(e.r, np.abs(v), se, ls="none", marker="o", ms=2.5, capsize=1.5, color=f"C{c}",
                        label=f"lambda/L = {e.lam:.3g}")
            f = s[k]["fits"][name]
            x = e.r[f["bins"]]
            for form, ls in (("exp", "-"), ("power", ":")):
                if f[form]["coef"] is not None:
                    ax.plot(x, model(form, f[form]["coef"], x), ls, color=f"C{c}", lw=1)
            ax.axvline(e.lam, color=f"C{c}", lw=0.6, ls="--")
        ax.axvline(next(iter(E.values())).fit_r_max, color="k", lw=0.8)
        ax.set_yscale("log")
        vals = [np.abs(e.modes()[name][0][(e.r >= e.lam) & (e.r <= e.fit_r_max)])
                for e in E.values() if e.params["L_over_lc"] == 29.1]
        vals = np.concatenate(vals) if vals else np.zeros(0)
        if np.any(vals > 0):
            ax.set_ylim(0.3 * np.min(vals[vals > 0]), 3 * np.max(vals))
        ax.set_xlim(0, 1.5 * next(iter(E.values())).fit_r_max)
        ax.set_xlabel("r / L")
        ax.set_title(f"|{name}| (solid: exp, dotted: power; window to W/4)", fontsize=8)
    axs[0].legend(fontsize=7)
    _save(fig, path)


def fig_continuum(s, path, plt):
    """g_r_0 and g_f_0 against the periodic continuum Green's function for the
    networks' own G and nu (no free parameter); both scaled by G / mu_aff so
    that the curves of different stiffness share one axis; below, data / continuum."""
    fig, axs = plt.subplots(2, 2, figsize=(11, 7), sharex=True, gridspec_kw=dict(height_ratios=(2, 1)))
    for c, v in enumerate(s.values()):
        r = np.array(v["r"])
        k_s = v["G"] / v["mu_aff"]
        for j, k in enumerate(("g_r_0", "g_f_0")):
            d, se, cont = (np.array(v[k]), np.array(v[k + "_se"]), np.array(v["cont_" + k]))
            axs[0, j].errorbar(r, k_s * d, k_s * se, ls="none", marker="o", ms=2, capsize=1,
                               color=f"C{c}", label=v["label"])
            axs[0, j].plot(r, k_s * cont, "-", color=f"C{c}", lw=1)
            if k == "g_r_0":
                axs[1, j].errorbar(r, d / cont, se / np.abs(cont), ls="none", marker="o", ms=2,
                                   capsize=1, color=f"C{c}")
            else:
                scale = np.max(np.abs(cont))
                axs[1, j].errorbar(r, (d - cont) / scale, se / scale, ls="none", marker="o", ms=2,
                                   capsize=1, color=f"C{c}")
    first = s[next(iter(s))]
    axs[0, 0].plot(first["r"], np.array(first["kelvin_g_r_0"]) * first["G"] / first["mu_aff"], "k:",
                   lw=1, label="infinite-sheet Kelvin (first point's nu)")
    axs[0, 0].set_ylabel(r"$(G/\mu_{aff})\, g^{(r)}_0$")
    axs[0, 1].set_ylabel(r"$(G/\mu_{aff})\, g^{(f)}_0$")
    axs[1, 0].set_ylabel("data / continuum")
    axs[1, 1].set_ylabel("(data - continuum) / max|continuum|")
    axs[1, 0].axhline(1, color="k", lw=0.6)
    axs[1, 1].axhline(0, color="k", lw=0.6)
    axs[1, 0].set_ylim(0.5, 2.0)
    for ax in axs.ravel():
        ax.axvline(first["window"][1], color="k", lw=0.6, ls="--")
    for ax in axs[1]:
        ax.set_xlabel("r / L")
    axs[0, 0].legend(fontsize=6)
    axs[0, 1].set_title("lines: periodic continuum, networks' own G and nu (no free parameter)", fontsize=8)
    _save(fig, path)


def fig_energy(s, path, plt):
    """Energy density per source (f = 1), parallel and perpendicular force, log-log,
    with the periodic continuum's for the networks' own G and nu (no free parameter)."""
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    for c, v in enumerate(s.values()):
        r = np.array(v["r"])
        for ax, k in zip(axs, ENERGY):
            ax.errorbar(r, v[k], v[k + "_se"], ls="none", marker="o", ms=2, capsize=1, color=f"C{c}",
                        label=v["label"])
            ax.plot(r, v["rhoE_continuum"], "-", color=f"C{c}", lw=1)
            ax.axvline(v["lam"], color=f"C{c}", lw=0.5, ls="--")
    for ax, k in zip(axs, ENERGY):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("r / L")
        ax.set_ylabel(k + " (per source, f = 1)")
        ax.axvline(next(iter(s.values()))["window"][1], color="k", lw=0.8)
    axs[0].legend(fontsize=6)
    axs[1].set_title("lines: periodic continuum, networks' own G and nu; dashed: lambda", fontsize=8)
    _save(fig, path)


def clean(o):
    """``o`` with arrays as lists, numpy scalars as Python ones, non-finite floats as None (JSON)."""
    if isinstance(o, dict):
        return {k: clean(v) for k, v in o.items()}
    if isinstance(o, np.ndarray):
        o = o.tolist()
    if isinstance(o, (list, tuple)):
        return [clean(v) for v in o]
    if isinstance(o, (bool, np.bool_)):
        return bool(o)
    if isinstance(o, (float, np.floating)):
        return float(o) if np.isfinite(o) else None
    if isinstance(o, np.integer):
        return int(o)
    return o


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default="runs/greens")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(HERE), "docs", "figures"))
    ap.add_argument("--box", type=float, default=6.0)
    ap.add_argument("--networks", type=int, default=160)
    ap.add_argument("--sources", type=int, default=64)
    ap.add_argument("--bulk", type=int, default=8)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--no-run", action="store_true")
    a = ap.parse_args(argv)
    os.makedirs(a.runs, exist_ok=True)
    os.makedirs(a.out, exist_ok=True)
    if not a.no_run:
        for lc, lam in POINTS:
            run_point(lc, lam, a)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from femnet.ensemble.analysis import Ensemble
    E, s = {}, {}
    for lc, lam in POINTS:
        t = tag(lc, lam, a.box)
        path = os.path.join(a.runs, f"{t}.h5")
        if os.path.exists(path):
            E[t] = Ensemble.load(path)
            s[t] = analyse(E[t], read_bulk(os.path.join(a.runs, f"bulk_{t}.txt")))
    if not E:
        raise SystemExit(f"no greens runs in {a.runs}")
    disc_path = os.path.join(a.out, "summary.json")
    disc = json.load(open(disc_path))["runs"] if os.path.exists(disc_path) else {}
    fig_xi(s, disc, os.path.join(a.out, "fig21_greens_xi_vs_lambda.png"), plt)
    fig_profiles(E, s, os.path.join(a.out, "fig22_greens_modes_loglin.png"), plt)
    fig_continuum(s, os.path.join(a.out, "fig23_greens_continuum.png"), plt)
    fig_energy(s, os.path.join(a.out, "fig24_greens_energy_density.png"), plt)
    summary = dict(points=s, near_field=near_field(s, disc), scaling=scaling(s))
    for v in s.values():                      # the bin masks stay out of the summary
        for f in v["fits"].values():
            f.pop("bins", None)
    with open(os.path.join(a.out, "greens_summary.json"), "w") as f:
        json.dump(clean(summary), f, indent=1)
    print(f"wrote figures 21-24 and greens_summary.json to {a.out}")


if __name__ == "__main__":
    main()
