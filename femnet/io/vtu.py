"""VTU output through meshio: line cells, displacement point data, energy cell data.

Opens in ParaView and ``pyvista.read``.  With ``midpoints`` the exact Hermite
midpoint of every segment is added and cells become quadratic (``line3``).
"""

import numpy as np


MEMBER_FIELDS = ("axial_force", "shear_force", "moment", "rotation", "stretch_energy", "bend_energy")


def _cell_data(forces):
    """Member forces as VTU cell data (moments and rotations as ``_a``/``_b`` pairs)."""
    out = {}
    for k in MEMBER_FIELDS:
        v = forces[k]
        if v.ndim == 2:
            out[f"{k}_a"], out[f"{k}_b"] = [v[:, 0]], [v[:, 1]]
        else:
            out[k] = [v]
    return out


def write_vtu(path, net, displacement=None, stretch_energy=None, bend_energy=None,
              midpoint_displacement=None, member_forces=None):
    """Network (+ solution) as VTU; ``member_forces`` a dict from
    :func:`femnet.frame.forces.frame_results` adds them as cell data."""
    import meshio

    pts = net.points
    cells = [("line", net.segments)]
    disp = displacement
    if midpoint_displacement is not None:
        mids = pts[net.segments[:, 0]] + 0.5 * net.segment_vectors()
        pts = np.vstack([pts, mids])
        idx = net.n_nodes + np.arange(net.n_segments)
        cells = [("line3", np.column_stack([net.segments, idx]))]
        if disp is not None:
            disp = np.vstack([disp, midpoint_displacement])
    points = np.column_stack([pts, np.zeros(len(pts))])
    point_data = {"boundary": np.concatenate([net.boundary, np.zeros(len(pts) - net.n_nodes, bool)]).astype(np.int8)}
    if disp is not None:
        point_data["displacement"] = np.column_stack([disp, np.zeros(len(disp))])
    cell_data = {"filament": [net.filament]}
    if stretch_energy is not None:
        cell_data["stretch_energy"] = [stretch_energy]
        cell_data["bend_energy"] = [bend_energy]
    if member_forces is not None:
        cell_data.update(_cell_data(member_forces))
        point_data["reaction"] = np.column_stack([member_forces["reaction"], np.zeros(net.n_nodes)])
    _write(path, meshio.Mesh(points, cells, point_data=point_data, cell_data=cell_data))


def _write(path, mesh):
    from femnet.io.atomic import atomic_path
    with atomic_path(path) as tmp:
        mesh.write(tmp, file_format="vtu")


def write_problem_vtu(path, sol):
    """A solved problem as VTU: displacement, applied force and reaction point
    data; fibre, member forces, energies cell data.  Periodic segments that
    cross the box are drawn to their image (an extra point per such end)."""
    import meshio
    p = sol.problem
    pts, seg = p.points, p.segments
    disp, react, force = sol.displacement, sol.reaction, sol.applied_force
    if p.box is not None and p.shift.any():
        cross = np.nonzero(p.shift.any(axis=1))[0]
        img = pts[seg[cross, 1]] + p.shift[cross] * p.box
        seg = seg.copy()
        seg[cross, 1] = len(pts) + np.arange(len(cross))
        pts = np.vstack([pts, img])
        img_u = disp[p.segments[cross, 1]]
        if p.strain is not None:
            img_u = img_u + (p.shift[cross] * p.box) @ np.asarray(p.strain).T
        disp = np.vstack([disp, img_u])
        react = np.vstack([react, np.zeros((len(cross), 2))])
        force = np.vstack([force, np.zeros((len(cross), 2))])
    z = lambda a: np.column_stack([a, np.zeros(len(a))])
    cell = _cell_data({k: getattr(sol, k) for k in MEMBER_FIELDS})
    cell["fibre"] = [p.filament]
    _write(path, meshio.Mesh(z(pts), [("line", seg)],
                             point_data={"displacement": z(disp), "reaction": z(react),
                                         "applied_force": z(force)},
                             cell_data=cell))
