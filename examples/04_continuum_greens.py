"""Clamped elastic disc: FE vs verified closed form vs the printed Appendix.

Usage: python examples/04_continuum_greens.py [-o OUTDIR] [--nu 0.5] [--rings 48]
Writes OUTDIR/continuum_greens.png (runs headless with MPLBACKEND=Agg).
"""
import argparse
import os

import numpy as np


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--outdir", default=".")
    ap.add_argument("--nu", type=float, default=0.5)
    ap.add_argument("--rings", type=int, default=48)
    args = ap.parse_args(argv)

    import matplotlib
    if not os.environ.get("DISPLAY"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from femnet.cli.continuum import compute

    os.makedirs(args.outdir, exist_ok=True)
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    cols, rows, _ = compute(nu=args.nu, load="monopole", nr=30, rings=args.rings)
    d = dict(zip(cols, rows.T))
    for ax, g in zip(axes[0, :2], ("g_r_0", "g_f_0")):
        ax.plot(d["r"], d[g + "_fe"], "o", ms=4, label="FE (P2, clamped)")
        ax.plot(d["r"], d[g + "_exact"], "-", label="verified closed form")
        ax.plot(d["r"], d[g + "_printed"], "--", label="Appendix as printed")
        ax.set_ylim(np.array([-1.5, 1.5]) * np.abs(d[g + "_exact"]).max())
        ax.set_xlabel("r / R"); ax.set_title(g.replace("_", " ")); ax.legend(fontsize=8)
    axes[0, 2].axis("off")
    cols, rows, info = compute(nu=args.nu, load="dipole", nr=30, rings=args.rings)
    d = dict(zip(cols, rows.T))
    for ax, h in zip(np.r_[axes[1], axes[0, 2:]], ("h_r_0", "h_r_2", "h_n_0", "h_n_2")):
        ax.axis("on")
        y = d["r"] ** 2
        ax.plot(d["r"], y * d[h + "_fe"], "o", ms=4, label="FE")
        ax.plot(d["r"], y * d[h + "_exact"], "-", label="verified (clamped)")
        ax.plot(d["r"], y * d[h + "_printed"], "--",
                label=f"printed x fitted amplitude ({info['amplitude_printed']:.2g})")
        ax.set_xlabel("r / R"); ax.set_title(f"r^2 {h}"); ax.legend(fontsize=8)
    fig.suptitle(f"Clamped disc, nu = {args.nu}: monopole g modes and quadrupole h modes")
    fig.tight_layout()
    out = os.path.join(args.outdir, "continuum_greens.png")
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
