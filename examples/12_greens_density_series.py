"""How the wall-free decay lengths scale with density (issue 23): a series in
L/l_c at fixed lambda/L, window systematics of every fitted length, local
decay-length profiles, and the density exponents (docs/reproduction.md,
claim 1; docs/greens.md).

    python examples/12_greens_density_series.py                  # run what is missing, then figures
    python examples/12_greens_density_series.py --no-run         # figures from existing runs
    python examples/12_greens_density_series.py --densities 10 15 --networks 2 --sources 4 --box 2.5 \\
        --runs /tmp/g --out /tmp/f                                # tiny

Each point is one resumable command line (rerunning continues or extends it):

    femnet greens --L-over-lc X --lambda-over-L 0.191 --box 6 -n N --sources 128 --seed 1 --no-dipole \\
        --workers 1 -q -o runs/h23/W6_LcX_lam0.191.h5

Per point and mode the three decay forms of :mod:`femnet.analysis.fits` are
fitted over [lambda, W/4] with their window systematics ([lambda, W/4],
[2 lambda, W/4], [lambda, W/6]); the local decay length xi(r) comes from a
sliding window of ``--width`` L.  The exponent beta of xi ~ l_c^beta is
fitted per window over the densities (statistical error: the points'
jackknife errors, points independent: different densities draw different
stick angles from the same seed); beta_sys is its largest change over the
documented windows.  Figures fig25 (local xi against r / sqrt(l_c L), r / L,
r / l_c) and fig26 (xi and the g_n_0 exponent against l_c, beta(r)) and
``greens_density_summary.json`` go to ``--out``; markdown tables go to stdout
(the exponents over all points and over L/l_c >= 15).
"""

import argparse
import importlib.util
import json
import os
import subprocess
import sys

import numpy as np

LAM = 0.191
#: L/l_c of the series and the networks per point of the committed runs
NETWORKS = {10.0: 256, 12.0: 128, 15.0: 128, 20.0: 64, 29.1: 48, 40.0: 24}
MODES = ("g_r_4", "g_f_4", "g_n_0", "g_f_2", "g_n_2", "g_r_2")
LOCAL = ("g_r_4", "g_f_4", "g_n_0")
#: the exponents are also fitted over the points with L/l_c >= DENSE (the range of the
#: issue-11 runs, away from the rigidity threshold L/l_c ~ 5.9)
DENSE = 15.0
#: windows of the issue's independent computation, for the window dependence of beta
EXTRA_WINDOWS = ((0.2, 1.0), (0.5, 1.5))
#: radii (units of L) at which the tables quote the local beta(r)
LOCAL_AT = (0.25, 0.5, 0.75, 1.0, 1.25)
HERE = os.path.dirname(os.path.abspath(__file__))


def tag(lc, box):
    return f"W{box:g}_Lc{lc:g}_lam{LAM:g}"


def run_point(lc, n, a):
    env = dict(os.environ, PYTHONPATH=os.path.dirname(HERE) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    subprocess.run([sys.executable, "-m", "femnet", "greens", "--L-over-lc", str(lc), "--lambda-over-L",
                    str(LAM), "--box", str(a.box), "-n", str(n), "--sources", str(a.sources), "--seed", "1",
                    "--no-dipole", "--workers", str(a.workers), "-q",
                    "-o", os.path.join(a.runs, f"{tag(lc, a.box)}.h5")], check=True, env=env)


def analyse(e, width):
    """Fits with window systematics, extra-window exp fits and local profiles of one run."""
    from femnet.analysis.fits import fit_forms, local_decay_lengths
    reps = e.mode_replicates()
    lo, hi = e.lam, e.fit_r_max
    fits = {k: fit_forms(e.r, reps[k], lo, hi) for k in MODES}
    for f in fits.values():
        f.pop("bins")
    extra = {k: [fit_forms(e.r, reps[k], a, b, forms=("exp",))["exp"] for a, b in EXTRA_WINDOWS]
             for k in LOCAL}
    local = {k: local_decay_lengths(e.r, reps[k], width) for k in LOCAL}
    return dict(label=e.label(), L_over_lc=float(e.params["L_over_lc"]), l_c=e.l_c, lam=e.lam,
                box=float(e.params["box"]), n_done=e.n_done, n_ok=e.n_ok, failures=e.failures,
                sources=int(e.store.scalars[:, 0].sum()), window=[lo, hi], fits=fits,
                extra={k: [[f["xi"], f["xi_se"], f["n_bins"]] for f in v] for k, v in extra.items()},
                local={k: {q: np.asarray(v[q]).tolist() for q in ("r", "xi", "xi_se", "rate", "rate_se")}
                       for k, v in local.items()})


def exponents(pts):
    """beta (xi ~ l_c^beta) per window for the exp and exp x power xi, the g_n_0
    power exponent's slope d p / d ln l_c, and beta(r) from the local xi."""
    from femnet.analysis.fits import log_slope, weighted_slope
    lc = np.array([v["l_c"] for v in pts])
    out = {}
    for name in MODES:
        res = {}
        for form in ("exp", "exp_power"):
            f = [v["fits"][name][form] for v in pts]
            per = [log_slope(lc, [x["xi_by_window"][w] for x in f], [x["xi_se_by_window"][w] for x in f])
                   for w in range(len(f[0]["windows"]))]
            b = [p[0] for p in per]
            res[form] = dict(windows=f[0]["windows"], beta_by_window=b, beta_se_by_window=[p[1] for p in per],
                             beta=b[0], beta_se=per[0][1],
                             beta_sys=float(np.nanmax(np.abs(np.array(b[1:]) - b[0]))) if np.isfinite(b[0]) else np.nan)
        if name in LOCAL:
            res["exp_extra_windows"] = dict(windows=[list(w) for w in EXTRA_WINDOWS], beta=[
                log_slope(lc, [v["extra"][name][w][0] for v in pts], [v["extra"][name][w][1] for v in pts])
                for w in range(len(EXTRA_WINDOWS))])
            r = np.array(pts[0]["local"][name]["r"])
            xi = np.array([v["local"][name]["xi"] for v in pts])
            se = np.array([v["local"][name]["xi_se"] for v in pts])
            br = np.array([log_slope(lc, xi[:, k], se[:, k]) for k in range(len(r))])
            res["beta_local"] = dict(r=r.tolist(), beta=br[:, 0].tolist(), beta_se=br[:, 1].tolist())
        if name == "g_n_0":
            f = [v["fits"][name]["power"] for v in pts]
            per = [weighted_slope(np.log(lc), [x["p_by_window"][w] for x in f], [x["p_se_by_window"][w] for x in f])
                   for w in range(len(f[0]["windows"]))]
            res["power"] = dict(windows=f[0]["windows"], dp_dlnlc_by_window=[p[0] for p in per],
                                dp_dlnlc_se_by_window=[p[1] for p in per])
        out[name] = res
    return out


def tables(pts, ex):
    """Markdown tables: xi +- stat +- sys per point, the window values, and beta."""
    def pm(v, se, sys=None):
        s = f"{v:.3g} ± {se:.2g}" if np.isfinite(v) else "-"
        return s + (f" ± {sys:.2g}" if sys is not None and np.isfinite(v) else "")
    lines = ["| L/l_c | networks (sources) | " + " | ".join(f"{k} xi" for k in LOCAL[:2])
             + " | g_n_0 p (power) | " + " | ".join(f"{k} xi by window" for k in LOCAL[:2]) + " |",
             "|---" * 6 + "|"]
    for v in pts:
        f = v["fits"]
        cells = [pm(f[k]["exp"]["xi"], f[k]["exp"]["xi_se"], f[k]["exp"]["xi_sys"]) for k in LOCAL[:2]]
        cells.append(pm(f["g_n_0"]["power"]["p"], f["g_n_0"]["power"]["p_se"], f["g_n_0"]["power"]["p_sys"]))
        cells += [" / ".join(f"{x:.3g}" for x in f[k]["exp"]["xi_by_window"]) for k in LOCAL[:2]]
        lines.append(f"| {v['L_over_lc']:g} | {v['n_ok']} ({v['sources']}) | " + " | ".join(cells) + " |")
    lines += ["", "| mode, form | beta ± stat ± sys | beta per window " + ", ".join(
        f"[{a:.3g}, {b:.3g}]" for a, b in pts[0]["fits"]["g_r_4"]["exp"]["windows"])
        + " | beta on " + ", ".join(f"[{a:g}, {b:g}]" for a, b in EXTRA_WINDOWS) + " |", "|---" * 4 + "|"]
    for name in MODES:
        for form in ("exp", "exp_power"):
            b = ex[name][form]
            extra = ex[name].get("exp_extra_windows") if form == "exp" else None
            lines.append(f"| {name} {form} | {pm(b['beta'], b['beta_se'], b['beta_sys'])} | "
                         + ", ".join(pm(x, s) for x, s in zip(b["beta_by_window"], b["beta_se_by_window"]))
                         + " | " + (", ".join(pm(*x) for x in extra["beta"]) if extra else "") + " |")
    for name in LOCAL[:2]:
        b = ex[name]["beta_local"]
        r = np.array(b["r"])
        at = [int(np.argmin(np.abs(r - x))) for x in LOCAL_AT]
        lines += ["", f"{name} local beta(r) (xi(r) ~ l_c^beta, sliding window): " + ", ".join(
            f"r = {r[k]:.3g}: {pm(b['beta'][k], b['beta_se'][k])}" for k in at)]
    p = ex["g_n_0"]["power"]
    lines += ["", "g_n_0 power exponent, d p / d ln l_c per window: " + ", ".join(
        pm(x, s) for x, s in zip(p["dp_dlnlc_by_window"], p["dp_dlnlc_se_by_window"]))]
    return "\n".join(lines)


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def fig_local(pts, path, plt, max_rel=0.5):
    """Local xi(r) per mode against r scaled by sqrt(l_c L), L and l_c (xi scaled alike);
    points with relative error above ``max_rel`` are left out."""
    fig, axs = plt.subplots(len(LOCAL), 3, figsize=(14, 3.6 * len(LOCAL)), squeeze=False)
    for i, name in enumerate(LOCAL):
        for c, v in enumerate(pts):
            d = v["local"][name]
            r, xi, se = (np.array(d[q], dtype=float) for q in ("r", "xi", "xi_se"))
            ok = np.isfinite(xi) & np.isfinite(se) & (se < max_rel * np.abs(xi)) & (r <= v["box"] / 2)
            for j, s in enumerate((np.sqrt(v["l_c"]), 1.0, v["l_c"])):
                axs[i, j].errorbar(r[ok] / s, xi[ok] / s, se[ok] / s, ls="none", marker="o", ms=2.5,
                                   capsize=1.5, color=f"C{c}", label=f"L/l_c = {v['L_over_lc']:g}")
                axs[i, j].axvline(v["window"][1] / s, color=f"C{c}", lw=0.5, ls=":")
        axs[i, 1].axhline(LAM, color="k", ls="--", lw=0.8, label=r"$\xi = \lambda$")
        for j, (xl, yl) in enumerate(((r"$r / \sqrt{l_c L}$", r"$\xi(r) / \sqrt{l_c L}$"),
                                      ("r / L", r"$\xi(r) / L$"), (r"$r / l_c$", r"$\xi(r) / l_c$"))):
            axs[i, j].set_xlabel(xl)
            axs[i, j].set_ylabel(yl)
            axs[i, j].set_title(f"{name}: local decay length (dotted: W/4)", fontsize=8)
    axs[0, 0].legend(fontsize=7)
    axs[0, 1].legend(fontsize=7)
    _save(fig, path)


def fig_density(pts, ex, path, plt):
    """xi of g_r_4, g_f_4 against l_c per fit window, the g_n_0 power exponent, beta(r)."""
    lc = np.array([v["l_c"] for v in pts])
    fig, axs = plt.subplots(1, 4, figsize=(17, 4.2))
    for ax, name in zip(axs[:2], ("g_r_4", "g_f_4")):
        f = [v["fits"][name]["exp"] for v in pts]
        for w, win in enumerate(f[0]["windows"]):
            y = np.array([x["xi_by_window"][w] for x in f], dtype=float)
            e = np.array([x["xi_se_by_window"][w] for x in f], dtype=float)
            b = ex[name]["exp"]
            ax.errorbar(lc * (1 + 0.02 * w), y, e, marker="os^"[w], ms=4, capsize=2, color=f"C{w}",
                        label=f"[{win[0]:.3g}, {win[1]:.3g}]: beta = {b['beta_by_window'][w]:.2f}"
                              f" ± {b['beta_se_by_window'][w]:.2f}")
        ax.plot(lc, 1.7 * np.sqrt(lc), "k:", lw=1, label=r"$1.7\sqrt{l_c L}$")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"$l_c / L$")
        ax.set_ylabel(r"$\xi / L$ (exp fit)")
        ax.set_title(f"{name}, lambda/L = {LAM}", fontsize=8)
        ax.legend(fontsize=6)
    f = [v["fits"]["g_n_0"]["power"] for v in pts]
    for w, win in enumerate(f[0]["windows"]):
        axs[2].errorbar(lc * (1 + 0.02 * w), [x["p_by_window"][w] for x in f],
                        [x["p_se_by_window"][w] for x in f], marker="os^"[w], ms=4, capsize=2,
                        color=f"C{w}", label=f"[{win[0]:.3g}, {win[1]:.3g}]")
    axs[2].set_xscale("log")
    axs[2].set_xlabel(r"$l_c / L$")
    axs[2].set_ylabel("p of g_n_0 ~ r^-p")
    axs[2].legend(fontsize=6)
    for c, name in enumerate(LOCAL):
        b = ex[name]["beta_local"]
        r, y, e = (np.array(b[q], dtype=float) for q in ("r", "beta", "beta_se"))
        ok = np.isfinite(y) & np.isfinite(e) & (e < 0.5) & (r <= pts[0]["window"][1])
        axs[3].errorbar(r[ok], y[ok], e[ok], marker="o", ms=2.5, capsize=1.5, ls="none", color=f"C{c}",
                        label=name)
    axs[3].axhline(0.5, color="k", ls=":", lw=1, label="sqrt(l_c L)")
    axs[3].axhline(0.0, color="k", lw=0.6)
    axs[3].set_xlabel("r / L")
    axs[3].set_ylabel(r"local $\beta(r)$: $\xi(r) \sim l_c^\beta$")
    axs[3].legend(fontsize=6)
    _save(fig, path)


def _example10():
    spec = importlib.util.spec_from_file_location("greens10", os.path.join(HERE, "10_greens_function.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default="runs/h23")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(HERE), "docs", "figures"))
    ap.add_argument("--densities", type=float, nargs="+", default=sorted(NETWORKS))
    ap.add_argument("--box", type=float, default=6.0)
    ap.add_argument("--networks", type=int, default=None, help="networks per point (default: NETWORKS)")
    ap.add_argument("--sources", type=int, default=128)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--width", type=float, default=0.5, help="sliding window of the local xi (units of L)")
    ap.add_argument("--no-run", action="store_true")
    a = ap.parse_args(argv)
    os.makedirs(a.runs, exist_ok=True)
    os.makedirs(a.out, exist_ok=True)
    if not a.no_run:
        for lc in a.densities:
            run_point(lc, a.networks or NETWORKS[lc], a)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from femnet.ensemble.analysis import Ensemble
    pts = []
    for lc in a.densities:
        path = os.path.join(a.runs, f"{tag(lc, a.box)}.h5")
        if os.path.exists(path):
            pts.append(analyse(Ensemble.load(path), a.width))
    if len(pts) < 2:
        raise SystemExit(f"need runs at two densities or more in {a.runs}")
    ex = exponents(pts)
    dense = [v for v in pts if v["L_over_lc"] >= DENSE]
    ex_dense = exponents(dense) if len(dense) >= 2 else None
    fig_local(pts, os.path.join(a.out, "fig25_greens_local_xi.png"), plt)
    fig_density(pts, ex, os.path.join(a.out, "fig26_greens_xi_vs_density.png"), plt)
    with open(os.path.join(a.out, "greens_density_summary.json"), "w") as f:
        json.dump(_example10().clean(dict(points=pts, exponents=ex, exponents_dense=ex_dense, dense_from=DENSE,
                                          width=a.width)), f, indent=1)
    print(tables(pts, ex))
    if ex_dense is not None:
        print(f"\nexponents over L/l_c >= {DENSE:g} only:\n")
        print(tables(dense, ex_dense).split("\n\n", 1)[1])
    print(f"wrote fig25, fig26 and greens_density_summary.json to {a.out}")


if __name__ == "__main__":
    main()
