"""Figures of 3D point-force runs (``femnet greens --dim 3``) from their shell tables.

Every function takes one or several 3D greens
:class:`~femnet.ensemble.analysis.Ensemble` objects (several = overlaid
curves, labelled by L/l_c, lambda/L and box) and a path, and writes one PNG
of the columns of :func:`femnet.greens.shells3d.shells` against ``r/L``,
with their jackknife errors over networks:

==============================  =============================================================
``g3d_projection.png``          projection of the network field on the periodic continuum
                                of the networks' own G and nu (1: the continuum)
``g3d_a1.png``                  the P_1 mode ``a_1`` of ``u_r`` (parallel force, scaled by
                                ``4 pi G r``) against the continuum's ``ac_1`` at the same nodes
``g3d_nonaffine.png``           relative L2 difference ``|u - uc| / |uc|`` per shell (log-log)
``g3d_azimuth.png``             the perpendicular force's ``m = 2`` azimuthal parts
                                (:func:`femnet.greens.shells3d.azimuthal`): of ``u_r``, ``b_3``
                                and the symmetry-forbidden ``bs_3``, ``b_2`` against ``a_1``; of
                                ``u . f``, ``uf_c2`` and the forbidden ``uf_s2`` against ``uf_0``;
                                with the continuum's; only for files that hold the azimuthal
                                moments (not written when none of the files does)
==============================  =============================================================

matplotlib is imported lazily, with the Agg backend, and every PNG is written atomically
(:func:`femnet.plot.figure.save_figure`).
"""

import os

from femnet.greens.shells3d import azimuthal, shells
from femnet.plot.figure import as_list, pyplot, save_figure

#: (file name, what is drawn) of :func:`all_figures3d`
FIGURES = ("g3d_projection.png", "g3d_a1.png", "g3d_nonaffine.png")
#: the figure of :func:`fig_azimuth`, added when a file holds the azimuthal moments
FIGURE_AZIMUTH = "g3d_azimuth.png"
LOADS = (("par", "force along n"), ("perp", "force perpendicular to n"))


def _label(e):
    return f"L/l_c {e.params['L_over_lc']:g}, lambda/L {e.lam / e.params['L']:.3g}, box {e.params['box']:g}"


def _errorbar(ax, table, key, **kw):
    ax.errorbar(table["r"], table[key], yerr=table[key + "_se"], capsize=2, marker="o", ms=3, **kw)


def fig_projection(ens, path):
    """Projection ``sum u.uc / sum |uc|^2`` per shell, both forces."""
    fig, axes = pyplot().subplots(1, 2, figsize=(9, 3.6), sharey=True)
    for e in as_list(ens):
        t = shells(e)
        for ax, (load, title) in zip(axes, LOADS):
            _errorbar(ax, t, f"{load}_proj", label=_label(e))
            ax.set_title(title)
    for ax in axes:
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.set_xlabel("r / L")
    axes[0].set_ylabel("projection on the periodic continuum")
    axes[0].legend(fontsize=7)
    return save_figure(fig, path)


def fig_a1(ens, path):
    """``a_1`` of the network (points) and of the continuum at the same nodes (lines)."""
    fig, ax = pyplot().subplots(figsize=(5, 3.8))
    for e in as_list(ens):
        t = shells(e)
        line = ax.errorbar(t["r"], t["par_a_1"], yerr=t["par_a_1_se"], capsize=2, marker="o",
                           ms=3, ls="none", label=_label(e) + ": network")
        ax.plot(t["r"], t["par_ac_1"], color=line[0].get_color(), label="continuum, own G and nu")
    ax.set_xlabel("r / L")
    ax.set_ylabel("a_1 = 4 pi G r x P_1 mode of u_r")
    ax.legend(fontsize=7)
    return save_figure(fig, path)


def fig_nonaffine(ens, path):
    """Relative L2 difference per shell, log-log, both forces."""
    fig, ax = pyplot().subplots(figsize=(5, 3.8))
    for e in as_list(ens):
        t = shells(e)
        for load, title in LOADS:
            _errorbar(ax, t, f"{load}_rel", label=f"{_label(e)}, {title}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("r / L")
    ax.set_ylabel("|u - uc| / |uc| per shell")
    ax.legend(fontsize=6)
    return save_figure(fig, path)


def fig_azimuth(ens, path):
    """The perpendicular force's ``m = 2`` parts per shell (files without the
    azimuthal moments are left out).  Left, ``u_r``: ``b_3`` (points), the modes
    that vanish by symmetry ``bs_3``, ``b_2`` (open), the continuum's ``bc_3``
    (line) and the axisymmetric ``a_1`` of the same force (dashed) for scale;
    right, ``u . f``: ``uf_c2`` (points; diamonds: in the equatorial band),
    the forbidden ``uf_s2`` (open), the continuum's ``ucf_c2`` (line) and the
    phi mean ``uf_0`` (dashed)."""
    fig, (ax, bx) = pyplot().subplots(1, 2, figsize=(10, 3.8))
    for e in as_list(ens):
        az = azimuthal(e)
        if az is None:
            continue
        t = shells(e)
        line = ax.errorbar(az["r"], az["perp_b_3"], yerr=az["perp_b_3_se"], capsize=2, marker="o", ms=3,
                           ls="none", label=_label(e) + ": b_3")
        col = line[0].get_color()
        for k, mk in (("perp_bs_3", "s"), ("perp_b_2", "^")):
            ax.errorbar(az["r"], az[k], yerr=az[k + "_se"], capsize=2, marker=mk, ms=3, ls="none",
                        mfc="none", color=col, label=k[5:] + " (0 by symmetry)")
        ax.plot(az["r"], az["perp_bc_3"], color=col, label="continuum bc_3")
        ax.plot(t["r"], t["perp_a_1"], color=col, ls="--", lw=0.8, label="a_1, perpendicular force")
        bx.errorbar(az["r"], az["perp_uf_c2"], yerr=az["perp_uf_c2_se"], capsize=2, marker="o", ms=3,
                    ls="none", color=col, label=_label(e) + ": uf_c2")
        bx.errorbar(az["r"], az["perp_uf_c2_eq"], yerr=az["perp_uf_c2_eq_se"], capsize=2, marker="D", ms=3,
                    ls="none", color=col, alpha=0.6, label="uf_c2, band |cos theta| <= 1/4")
        bx.errorbar(az["r"], az["perp_uf_s2"], yerr=az["perp_uf_s2_se"], capsize=2, marker="s", ms=3,
                    ls="none", mfc="none", color=col, label="uf_s2 (0 by symmetry)")
        bx.plot(az["r"], az["perp_ucf_c2"], color=col, label="continuum ucf_c2")
        bx.plot(az["r"], az["perp_uf_0"], color=col, ls="--", lw=0.8, label="uf_0 (phi mean)")
    for a, what in ((ax, "m = 2 modes of u_r (units of a_1)"), (bx, "4 pi G r u.f: cos/sin 2phi parts")):
        a.axhline(0.0, color="k", lw=0.6)
        a.set_xlabel("r / L")
        a.set_ylabel(what)
        a.legend(fontsize=6)
    return save_figure(fig, path)


def all_figures3d(ens, outdir):
    """Write :data:`FIGURES` (and :data:`FIGURE_AZIMUTH` when a file holds the
    azimuthal moments) for the 3D greens results ``ens`` into ``outdir``; returns paths."""
    os.makedirs(outdir, exist_ok=True)
    p = lambda name: os.path.join(outdir, name)  # noqa: E731
    paths = [fig(ens, p(name)) for fig, name in zip((fig_projection, fig_a1, fig_nonaffine), FIGURES)]
    if any(azimuthal(e) is not None for e in as_list(ens)):
        paths.append(fig_azimuth(ens, p(FIGURE_AZIMUTH)))
    return paths
