"""Time of one 3D nonlinear shear curve: a hinged FCC lattice (l_b 0.1), 25 equal steps to 0.5
(docs/performance.md, "3D nonlinear shear").

Run: ``python benchmarks/shear3d_speed.py CELLS P`` (cells per side, bond probability).
"""
import sys, time, os
import numpy as np
from femnet.nonlinear.shear import shear_run, strain_steps
cells, p = int(sys.argv[1]), float(sys.argv[2])
g = strain_steps(0.5, 25, "linear")
t = time.time()
r = shear_run(0.0, None, 1, g, lattice=dict(kind="fcc", cells=cells, crosslinks="hinged", p=p), l_b=0.1)
w = time.time() - t
print(f"fcc cells {cells} p {p} l_b 0.1: {r.status} {r.reason[:100]} n_dof {r.n_dof} elements {r.n_elements} wall {w:.1f}s "
      f"iterations/step mean {np.mean(r.iterations):.2f} max {np.max(r.iterations)} factorizations {r.factorizations} "
      f"({r.factorizations / 25:.2f}/step) K(0.5)/G {r.values['modulus'][-1] / r.values['modulus'][0]:.3f} load {os.getloadavg()}")
