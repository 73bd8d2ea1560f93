"""Write the graded unit-disc meshes used by femnet.continuum (meshio VTU).

Run from the repository root:  python meshes/make_disc_meshes.py
Rings r_k = (k/n)^2, vertices per ring a multiple of 4 (see femnet/continuum/mesh.py).
"""
import meshio
import numpy as np

from femnet.continuum.mesh import graded_disc, mesh_path

for n in (8, 16, 32, 48, 64):
    p, t = graded_disc(n, 2.0, 1.0)
    path = mesh_path(n, 2.0)
    meshio.write(path, meshio.Mesh(np.c_[p.T, np.zeros(p.shape[1])], [("triangle", t.T)]))
    print(path.name, p.shape[1], "vertices", t.shape[1], "triangles")
