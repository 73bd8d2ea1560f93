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


def picture_format(fig, path):
    """The file type of ``path`` from its extension (``"png"`` without one);
    :class:`~femnet.errors.FemnetError` naming ``path`` where matplotlib cannot
    write it.  Given to ``savefig`` explicitly: the atomic write goes through a
    temporary name, which for a destination without an extension carries a
    suffix of its own that matplotlib would take for the type."""
    import os

    from femnet.errors import FemnetError
    ext = os.path.splitext(os.fspath(path))[1][1:].lower() or "png"
    supported = fig.canvas.get_supported_filetypes()
    if ext not in supported:
        raise FemnetError(f"{os.fspath(path)}: cannot write a picture of type {ext!r} "
                          f"(one of {', '.join(sorted(supported))})")
    return ext


def save_figure(fig, path, dpi=120, tight=True):
    """Write ``fig`` to ``path`` atomically (a half-written picture never
    appears under its name), in the type of its extension (PNG without one,
    :func:`picture_format`), close it and return ``path``; ``tight``: lay it
    out with ``tight_layout`` first."""
    from femnet.io.atomic import atomic_path
    try:
        fmt = picture_format(fig, path)
        if tight:
            fig.tight_layout()
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi, format=fmt)
    finally:
        pyplot().close(fig)
    return path
