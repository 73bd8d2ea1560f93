"""Pictures of single networks: filaments and log-calibrated displacement arrows (paper Fig. 1)."""

import numpy as np


def _mpl():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def draw_network(ax, net, color="0.6", lw=0.4):
    from matplotlib.collections import LineCollection
    a = net.points[net.segments[:, 0]]
    b = a + net.segment_vectors()
    ax.add_collection(LineCollection(np.stack([a, b], axis=1), colors=color, linewidths=lw))
    ax.set_aspect("equal")
    ax.autoscale_view()


def plot_displacement(net, displacement, path, title=None, decades=4):
    """Network plus arrows whose length is logarithmic in ``|u|`` (paper Fig. 1)."""
    plt = _mpl()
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
    fig.savefig(path, dpi=150)
    plt.close(fig)
