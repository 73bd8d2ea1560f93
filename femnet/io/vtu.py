"""VTU output through meshio, one writer for networks and problems, 2D and 3D:
line cells, displacement / reaction / applied force point data, member force
and energy cell data.  Points and vectors always have three components (2D:
z = 0; 3D: the real z).

Opens in ParaView and ``pyvista.read``.  Written atomically
(:func:`femnet.io.atomic.atomic_path`) and always in the VTU format, whatever
the file name's extension.  With ``midpoints`` the exact Hermite
midpoint of every segment is added and cells become quadratic (``line3``).
"""

import numpy as np

from femnet.frame.solution import FIELDS
from femnet.io.atomic import atomic_path

#: the fields written as cell data (:data:`~femnet.frame.solution.FIELDS` on segments)
MEMBER_FIELDS = tuple(f.name for f in FIELDS if f.on == "segment" and f.vtu)
#: the fields written as point data besides the displacement (drawn to the periodic images)
POINT_FIELDS = tuple(f.name for f in FIELDS if f.on == "node" and f.vtu and f.name != "displacement")


def _cell_data(forces):
    """Member forces as VTU cell data: per-end arrays (m, 2) or (m, 2, 3) as
    ``_a``/``_b`` pairs of scalars or 3-component vectors."""
    out = {}
    for k, v in forces.items():
        if v.ndim >= 2:
            out[f"{k}_a"], out[f"{k}_b"] = [v[:, 0]], [v[:, 1]]
        else:
            out[k] = [v]
    return out


def write_vtu(path, model, solution=None, midpoints=False):
    """A network or problem (``model``, 2D or 3D), and its ``solution``, as VTU.

    Point data: ``boundary`` (1 where a translation is supported) and, with a
    solution, ``displacement``, ``reaction`` and ``applied_force`` (3
    components).  Cell data: ``fibre`` (the fibre, or filament, of every
    segment) and, with a solution, whatever of :data:`MEMBER_FIELDS` it holds
    (energies, member forces; per-end values as ``_a``/``_b`` pairs: 2D
    moments and rotations scalars, 3D rotations, end forces and end moments
    3-component vectors).  Periodic segments
    that cross the box are drawn to their image (an extra point per such
    end, displaced by the image's displacement).  ``midpoints``: quadratic
    ``line3`` cells through the exact Hermite midpoints
    (``solution.midpoint_displacement``).
    """
    import meshio
    pts, seg = np.asarray(model.points, float), np.asarray(model.segments)
    n = len(pts)
    sol = solution
    disp = None if sol is None else sol.displacement
    if model.box is not None and model.shift.any():
        cross = np.nonzero(model.shift.any(axis=1))[0]
        pts = np.vstack([pts, pts[seg[cross, 1]] + model.shift[cross] * model.box])
        seg = seg.copy()
        seg[cross, 1] = n + np.arange(len(cross))
        if disp is not None:
            img_u = disp[model.segments[cross, 1]]
            strain = getattr(model, "strain", None)
            if strain is not None:
                img_u = img_u + (model.shift[cross] * model.box) @ np.asarray(strain).T
            disp = np.vstack([disp, img_u])
    cells = [("line", seg)]
    if midpoints:
        mids = pts[seg[:, 0]] + 0.5 * model.segment_vectors()
        seg = np.column_stack([seg, len(pts) + np.arange(len(seg))])
        pts = np.vstack([pts, mids])
        cells = [("line3", seg)]
        if disp is not None:
            disp = np.vstack([disp, sol.midpoint_displacement])
    extra = len(pts) - n
    dim = pts.shape[1]
    z = lambda a: a if dim == 3 else np.column_stack([a, np.zeros(len(a))])
    pad = lambda a: np.vstack([a, np.zeros((extra,) + a.shape[1:])])
    boundary = np.asarray(model.fix, bool)[:, :dim].any(axis=1)
    point_data = {"boundary": np.concatenate([boundary, np.zeros(extra, bool)]).astype(np.int8)}
    cell_data = {"fibre": [np.asarray(model.filament)]}
    if sol is not None:
        point_data["displacement"] = z(disp)
        for k in POINT_FIELDS:
            if getattr(sol, k) is not None:
                point_data[k] = z(pad(getattr(sol, k)))
        cell_data.update(_cell_data({k: getattr(sol, k) for k in MEMBER_FIELDS
                                     if getattr(sol, k) is not None}))
    _write(path, meshio.Mesh(z(pts), cells, point_data=point_data, cell_data=cell_data))


def _write(path, mesh):
    with atomic_path(path) as tmp:
        mesh.write(tmp, file_format="vtu")


def write_triangles(path, p, t):
    """A triangle mesh (``p`` (2, n) points, ``t`` (3, m) vertex indices) as VTU, atomically."""
    import meshio
    _write(path, meshio.Mesh(np.c_[p.T, np.zeros(p.shape[1])], [("triangle", t.T)]))


def read_triangles(path):
    """``(p (2, n), t (3, m))`` of a VTU triangle mesh (:func:`write_triangles`)."""
    import meshio
    m = meshio.read(path)
    return m.points[:, :2].T.copy(), m.get_cells_type("triangle").T.copy()
