"""What every figure module shares: matplotlib on the Agg backend, imported
lazily (:func:`pyplot`), and the atomic PNG write (:func:`save_figure`)."""


def pyplot():
    """``matplotlib.pyplot`` with the non-interactive Agg backend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def as_list(items):
    """``items`` as a list: a list or tuple as it is, anything else as one item."""
    return list(items) if isinstance(items, (list, tuple)) else [items]


def save_figure(fig, path, dpi=120, tight=True):
    """Write ``fig`` to ``path`` atomically (a half-written PNG never appears
    under its name), close it and return ``path``; ``tight``: lay it out
    with ``tight_layout`` first."""
    from femnet.io.atomic import atomic_path
    if tight:
        fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi)
    pyplot().close(fig)
    return path
