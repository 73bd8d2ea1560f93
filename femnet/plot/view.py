"""``femnet view``: a solution (``.npz``) or VTU file drawn with pyvista, deformed and coloured.

2D and 3D files alike (2D points are drawn at z = 0 and seen from above, 3D
networks from an isometric camera).  Fields: ``displacement`` (point data,
coloured by ``|u|`` on a log scale), ``stretch_energy``, ``bend_energy`` and
(3D) ``twist_energy`` (cell data, log scale) and
``axial_force`` (cell data, signed: diverging colour map symmetric about 0),
read from a solution npz (keys of :mod:`femnet.io.npz`) or from the point /
cell data of a VTU written by ``femnet solve --vtu``.  The nodes are moved by
``scale * u``; the default scale makes the largest displacement 5 % of the
network's size (:func:`femnet.plot.network.auto_scale`).  numpy and pyvista are
imported inside the functions: ``femnet --help`` reads :data:`FIELDS` only.
"""

import os
import zlib

from femnet.errors import FemnetError, arg

FIELDS = ("displacement", "axial_force", "stretch_energy", "bend_energy", "twist_energy")
#: fields that live on the segments (cells) rather than the nodes (points)
CELL_FIELDS = ("axial_force", "stretch_energy", "bend_energy", "twist_energy")


#: largest drawn coordinate: VTK renders in single precision (float32 up to 3.4e38;
#: a picture of nodes at 1e307 came out blank), with headroom for the camera's arithmetic
MAX_COORDINATE = 1e30
#: picture formats of ``plotter.screenshot`` (by the file name's extension)
PICTURE_EXTENSIONS = (".png", ".jpeg", ".jpg", ".bmp", ".tif", ".tiff")


def check_picture_name(path):
    """Refuse a picture name whose extension (lower case) names no format pyvista
    writes (the argument ``screenshot`` of :func:`render`)."""
    ext = os.path.splitext(os.fspath(path))[1]
    if ext not in PICTURE_EXTENSIONS:            # pyvista reads them in lower case only
        raise FemnetError(f"{arg('screenshot')} {path}: expected a picture file name ending in "
                          f"{', '.join(PICTURE_EXTENSIONS)}, got {ext or 'no extension'!r}")


def _from_npz(path):
    import numpy as np
    from femnet.io.npz import load_solution
    model, d = load_solution(path)
    n, dim = d["points"].shape
    z = (lambda a: a) if dim == 3 else (lambda a: np.column_stack([a, np.zeros(n)]))
    pts = z(d["points"])
    point = {"displacement": z(d["displacement"])}
    # contracted segments (--min-segment) have NaN member forces: drawn as 0
    cell = {k: np.nan_to_num(d[k]) for k in CELL_FIELDS if k in d}
    return pts, d["segments"], point, cell, d["fix"][:, :dim].any(axis=1)


def _from_vtu(path):
    import meshio
    import numpy as np
    from meshio import vtu
    try:
        m = vtu.read(path)   # the VTU reader itself: meshio.read() calls sys.exit on failure
    except FileNotFoundError:
        raise FemnetError(f"{path}: no such file") from None
    except (meshio.ReadError, ValueError, KeyError, IndexError, TypeError, OSError,
            SyntaxError, EOFError, zlib.error) as exc:   # SyntaxError: XML ParseError
        raise FemnetError(f"{path}: not a readable VTU file ({type(exc).__name__})") from None
    lines = [c.data for c in m.cells if c.type in ("line", "line3")]
    if len(lines) != 1 or len(m.cells) != 1:
        raise FemnetError(f"{path}: expected one block of line cells (a femnet network), "
                          f"got {', '.join(c.type for c in m.cells) or 'no cells'}")
    seg = np.asarray(lines[0][:, :2], dtype=np.int64)
    pts = np.asarray(m.points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3) or not np.isfinite(pts).all():
        raise FemnetError(f"{path}: points: expected finite (n, 3) coordinates")
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    if seg.size and (seg.min() < 0 or seg.max() >= len(pts)):
        raise FemnetError(f"{path}: cells: node indices out of range")
    point = {}
    if "displacement" in m.point_data:
        point["displacement"] = _checked(m.point_data["displacement"], (len(pts),), path,
                                         "point data 'displacement'", columns=(2, 3))
        if point["displacement"].shape[1] == 2:
            point["displacement"] = np.column_stack([point["displacement"], np.zeros(len(pts))])
    # NaN member forces mark contracted segments (femnet solve --min-segment): drawn as 0
    cell = {k: _checked(_nan_to_zero(m.cell_data[k][0]), (len(seg),), path, f"cell data {k!r}")
            for k in CELL_FIELDS if k in m.cell_data}
    boundary = np.asarray(m.point_data.get("boundary", np.zeros(len(pts))), dtype=bool)
    return pts, seg, point, cell, boundary.reshape(-1)[:len(pts)]


def _nan_to_zero(a):
    import numpy as np
    a = np.asarray(a)
    return np.where(np.isnan(a), 0.0, a) if a.dtype.kind == "f" else a


def _checked(a, rows, path, what, columns=None):
    import numpy as np
    a = np.asarray(a)
    if a.dtype.kind not in "fiu":
        raise FemnetError(f"{path}: {what}: expected numbers, got dtype {a.dtype}")
    a = a.astype(float)
    ok = a.shape[:1] == rows and (a.ndim == 1 if columns is None
                                  else a.ndim == 2 and a.shape[1] in columns)
    if not ok:
        raise FemnetError(f"{path}: {what}: expected {rows[0]} rows, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise FemnetError(f"{path}: {what}: expected finite values")
    return a


def load_view(path):
    """``(points (n, 3), segments (m, 2), point fields, cell fields, boundary)`` of a file.

    ``.vtu`` files are read with meshio, anything else as a solution npz.
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FemnetError(f"{path}: no such file")
    return (_from_vtu if path.lower().endswith(".vtu") else _from_npz)(path)


def has_display():
    """Whether an interactive window can be opened (X11 / Wayland; always on Windows, macOS)."""
    if os.name == "nt" or os.uname().sysname == "Darwin":
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def quiet_offscreen():
    """VTK's warnings off, its errors kept: rendering off-screen without an X server
    it warns about the missing display before it falls back (call before
    ``pyvista.Plotter(off_screen=True)``)."""
    from vtkmodules.vtkCommonCore import vtkLogger
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)


def deformed_mesh(path, field="displacement", scale=None):
    """The picture: a pyvista mesh of ``path`` moved by ``scale * u``, coloured by ``field``.

    Parameters
    ----------
    path : str
        solution ``.npz`` or ``.vtu``.
    field : str
        one of :data:`FIELDS`; refused, naming the fields the file has, when absent.
    scale : float, optional
        displacement magnification (default: largest displacement = 5 % of the size).

    Returns
    -------
    mesh : pyvista.PolyData
        line cells on the moved nodes; the colour values under ``info["title"]``
        (point data for the displacement magnitude, cell data otherwise).
    boundary : ndarray of bool
        the pinned wall nodes.
    info : dict
        ``field``, ``scale``, ``title`` and the ``add_mesh`` keywords (colour
        map, limits, log scale for the non-negative fields).
    """
    import numpy as np

    from femnet.plot.network import auto_scale

    if field not in FIELDS:
        raise FemnetError(f"{arg('field')}: expected one of {', '.join(FIELDS)}, got {field!r}")
    points, seg, point, cell, boundary = load_view(path)
    available = [f for f in FIELDS if f in point or f in cell]
    if field not in available:
        raise FemnetError(f"{path} has no field {field!r}; available: "
                          f"{', '.join(available) or 'none'}")
    u = point.get("displacement")
    if scale is None:
        scale = 0.0 if u is None else auto_scale(points, u)
    elif u is None and scale != 0:
        raise FemnetError(f"{arg('scale')}: {path} has no displacement to scale")

    import pyvista as pv
    with np.errstate(over="ignore", invalid="ignore"):
        moved = points + (scale * u if u is not None else 0.0)
    if not np.isfinite(moved).all():
        raise FemnetError(f"{arg('scale')}: {scale:g} moves nodes to infinity; expected a smaller scale")
    reach = float(np.abs(moved).max(initial=0.0))
    if reach > MAX_COORDINATE:
        raise FemnetError(f"{arg('scale')}: {scale:g} moves nodes to {reach:.1e}, beyond the "
                          f"{MAX_COORDINATE:g} that VTK's single-precision rendering draws; "
                          f"expected a smaller scale")
    mesh = pv.PolyData(moved,
                       lines=np.column_stack([np.full(len(seg), 2), seg]).ravel())
    kw = dict(line_width=2.5, show_scalar_bar=True)
    if field == "displacement":
        values, on, title = np.linalg.norm(u, axis=1), "point", "displacement"
    else:
        values, on, title = cell[field], "cell", field.replace("_", " ")
    if field == "axial_force":   # signed: diverging map symmetric about zero
        top = np.abs(values).max() or 1.0
        kw.update(cmap="coolwarm", clim=(-top, top))
        title += " (tension > 0)"
    else:                        # non-negative, spans decades: log colour scale
        positive = values[values > 0]
        low = np.percentile(positive, 2) if len(positive) else 1e-300
        values = np.clip(values, low, None)
        kw.update(cmap="magma_r", log_scale=True, clim=(low, max(values.max(), low * 10)))
    (mesh.point_data if on == "point" else mesh.cell_data)[title] = values
    kw.update(scalars=title, preference=on)
    return mesh, boundary, dict(field=field, scale=scale, title=title, kw=kw)


def render(path, field="displacement", scale=None, screenshot=None, window=(1150, 1000)):
    """Draw ``path``; with ``screenshot`` (or without a display) render off-screen to a PNG.

    Parameters
    ----------
    path : str
        solution ``.npz`` or ``.vtu``.
    field : str
        one of :data:`FIELDS` (see :func:`deformed_mesh`).
    scale : float, optional
        displacement magnification (default: largest displacement = 5 % of the size).
    screenshot : str, optional
        PNG to write (atomically); implies off-screen rendering.  Without a
        display and without it: ``FILE_FIELD.png`` in the current folder.
    window : tuple of int
        window / picture size in pixels.

    Returns
    -------
    dict
        ``field``, ``scale`` and ``screenshot`` (None when interactive).
    """
    import numpy as np
    import pyvista as pv

    from femnet.io.atomic import atomic_path

    mesh, boundary, info = deformed_mesh(path, field, scale)
    off = screenshot is not None or not has_display()
    if off:
        quiet_offscreen()
    plotter = pv.Plotter(off_screen=off, window_size=list(window))
    plotter.set_background("white")
    bar = dict(title=info["title"], vertical=True, position_x=0.88, position_y=0.1,
               height=0.8, width=0.05, fmt="%.1e")
    plotter.add_mesh(mesh, scalar_bar_args=bar, **info["kw"])
    if boundary.any():
        plotter.add_points(mesh.points[boundary], color="black", point_size=5,
                           render_points_as_spheres=True)
    plotter.add_text(f"{os.path.basename(path)}: {field}, displacements x {info['scale']:.3g}",
                     position="upper_left", font_size=10, color="black")
    if np.ptp(mesh.points[:, 2]) > 0:           # a 3D network
        plotter.view_isometric()
    else:
        plotter.view_xy()
    plotter.camera.zoom(1.15)
    out = dict(field=field, scale=info["scale"], screenshot=None)
    if not off:
        plotter.show()
        return out
    if screenshot is None:
        screenshot = os.path.splitext(os.path.basename(path))[0] + f"_{field}.png"
    with atomic_path(screenshot) as tmp:
        plotter.screenshot(tmp)
    plotter.close()
    out["screenshot"] = screenshot
    return out
