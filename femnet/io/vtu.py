"""VTU output through meshio: line cells, displacement point data, energy cell data.

Opens in ParaView and ``pyvista.read``.  Written atomically
(:func:`femnet.io.atomic.atomic_path`) and always in the VTU format, whatever
the file name's extension.  With ``midpoints`` the exact Hermite
midpoint of every segment is added and cells become quadratic (``line3``).
"""

import numpy as np

from femnet.io.atomic import atomic_path


def write_vtu(path, net, displacement=None, stretch_energy=None, bend_energy=None,
              midpoint_displacement=None):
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
    mesh = meshio.Mesh(points, cells, point_data=point_data, cell_data=cell_data)
    with atomic_path(path) as tmp:
        mesh.write(tmp, file_format="vtu")
