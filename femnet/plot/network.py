"""Pictures of single networks: the paper's Fig. 1 arrows and the demo's deformed network."""

import numpy as np

from femnet.plot.figure import pyplot, save_figure


def draw_network(ax, net, color="0.6", lw=0.4):
    from matplotlib.collections import LineCollection
    a = net.points[net.segments[:, 0]]
    b = a + net.segment_vectors()
    ax.add_collection(LineCollection(np.stack([a, b], axis=1), colors=color, linewidths=lw))
    ax.set_aspect("equal")
    ax.autoscale_view()


def plot_displacement(net, displacement, path, title=None, decades=4):
    """Network plus arrows whose length is logarithmic in ``|u|`` (paper Fig. 1)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 6))
    draw_network(ax, net)
    mag = np.hypot(*displacement.T)
    free = ~net.boundary & (mag > 0)
    top = mag[free].max()
    # arrow length ~ log10(|u|/|u|_max) + decades, clipped at 0: spans `decades` decades
    length = np.clip(np.log10(mag[free] / top) + decades, 0, None) / decades * 0.06 * net.R
    direction = displacement[free] / mag[free, None]
    p = net.points[free]
    ax.quiver(p[:, 0], p[:, 1], *(direction * length[:, None]).T, angles="xy",
              scale_units="xy", scale=1, color="tab:blue", width=0.002)
    o = net.points[net.origin]
    ax.plot(*o, "o", color="tab:red", ms=4)
    circle = plt.Circle((0, 0), net.R, fill=False, color="k", lw=1)
    ax.add_patch(circle)
    ax.set_xlim(-1.05 * net.R, 1.05 * net.R)
    ax.set_ylim(-1.05 * net.R, 1.05 * net.R)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    save_figure(fig, path, dpi=150, tight=False)


def auto_scale(points, displacement, fraction=0.05):
    """Magnification making the largest ``|u|`` ``fraction`` of the network's size.

    ``points`` (n, 2) positions, ``displacement`` (n, 2 or 3); 1 when nothing moves.
    """
    top = np.max(np.linalg.norm(displacement, axis=1)) if len(displacement) else 0.0
    size = np.ptp(points, axis=0).max() if len(points) else 1.0
    return fraction * size / top if top > 0 else 1.0


def plot_demo(net, displacement, force, path, title=None, scale=None, decades=None):
    """The demo picture: deformed network coloured by ``log |u|``, force, wall, radial decay.

    Left: segments drawn between their displaced end nodes (displacements
    magnified by ``scale``, default :func:`auto_scale`), each coloured by the
    mean ``|u|`` of its ends on a logarithmic colour scale, the point force as
    a red arrow at the origin, the pinned wall as a hatched circle.  Right:
    ``|u|`` of every free node against its distance from the origin, log
    scale, with the median per radial bin: the decay the picture is about.

    Parameters
    ----------
    net : Network
        a disc network (``net.R`` the wall radius).
    displacement : ndarray, shape (n, 2)
        nodal displacements.
    force : ndarray, shape (2,)
        the force applied at ``net.origin`` (drawn to a fixed length).
    path : str
        PNG file, written atomically.
    title : str, optional
        figure title.
    scale : float, optional
        displacement magnification of the left panel.
    decades : float, optional
        colour range in decades below the largest ``|u|`` (default: down to
        the 2nd percentile of the free nodes' ``|u|``).
    """
    from matplotlib.collections import LineCollection
    from matplotlib.colors import LogNorm
    from matplotlib.patches import Circle, Wedge
    plt = pyplot()

    mag = np.hypot(*displacement.T)
    free = ~net.boundary & (mag > 0)
    top = mag[free].max()
    low = top * 10.0 ** -decades if decades else np.percentile(mag[free], 2)
    norm = LogNorm(vmin=low, vmax=top)
    s = auto_scale(net.points, displacement) if scale is None else scale
    moved = net.points + s * displacement
    a, b = net.segments.T
    seg_u = np.clip(0.5 * (mag[a] + mag[b]), low, top)
    R = net.R

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 5.2), width_ratios=(1.15, 1))
    lines = LineCollection(np.stack([moved[a], moved[b]], axis=1), array=seg_u, norm=norm,
                           cmap="magma_r", linewidths=0.7)
    ax.add_collection(lines)
    ax.add_patch(Circle((0, 0), R, fill=False, color="k", lw=2.5))
    ax.add_patch(Wedge((0, 0), 1.06 * R, 0, 360, width=0.06 * R, fill=False, color="0.4",
                       lw=0, hatch="////"))
    o = moved[net.origin]
    f = np.asarray(force, float)
    fhat = f / np.hypot(*f) if np.hypot(*f) > 0 else np.zeros(2)
    ax.annotate("", xy=o + 0.28 * R * fhat, xytext=o,
                arrowprops=dict(arrowstyle="-|>", color="tab:blue", lw=2.5, mutation_scale=20))
    ax.plot(*o, "o", color="tab:blue", ms=5, zorder=5)
    ax.text(*(o + 0.31 * R * fhat), "f", color="tab:blue", fontsize=13, ha="center",
            va="center", fontweight="bold")
    ax.text(0.80 * R, -0.86 * R, "pinned wall", fontsize=9, ha="center", va="center",
            rotation=45, bbox=dict(fc="white", ec="none", pad=1))
    ax.set_xlim(-1.1 * R, 1.1 * R)
    ax.set_ylim(-1.1 * R, 1.1 * R)
    ax.set_aspect("equal")
    ax.set_xlabel("x / L")
    ax.set_ylabel("y / L")
    ax.set_title(f"deformed network (displacements x {s:.3g})", fontsize=10)
    cb = fig.colorbar(lines, ax=ax, fraction=0.046, pad=0.03)
    cb.set_label("|u|   (units L = mu = 1, |f| = 1)")

    r = np.hypot(*(net.points - net.points[net.origin]).T)
    ax2.scatter(r[free], mag[free], s=3, c=mag[free], norm=norm, cmap="magma_r", alpha=0.6,
                lw=0, rasterized=True)
    edges = np.linspace(0, R, 21)
    k = np.digitize(r[free], edges) - 1
    med = np.array([np.median(mag[free][k == i]) if np.any(k == i) else np.nan
                    for i in range(len(edges) - 1)])   # 20 bins, not a loop over nodes
    ax2.plot(0.5 * (edges[1:] + edges[:-1]), med, "-o", color="k", ms=3, label="median")
    ax2.axvline(R, color="k", lw=2.5)
    ax2.text(0.985 * R, low, "wall", rotation=90, ha="right", va="bottom", fontsize=9)
    ax2.set_yscale("log")
    ax2.set_ylim(low / 3, top * 2)
    ax2.set_xlim(0, 1.03 * R)
    ax2.set_xlabel("distance from the force r / L")
    ax2.set_ylabel("|u| of each crosslink")
    ax2.set_title("decay of the displacement", fontsize=10)
    ax2.legend(loc="upper right", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    save_figure(fig, path, dpi=150, tight=False)
