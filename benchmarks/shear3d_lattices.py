"""Stiffening of diluted hinged FCC lattices (3D) at three bending lengths: small ensembles
(docs/nonlinear.md, "3D networks").

Run: ``python benchmarks/shear3d_lattices.py P N`` (bond probability P, N lattices per
bending length: seeds 1..N, 3 cells, 12 equal strain steps to 0.5).
"""
import sys, time
import numpy as np
from femnet.nonlinear.shear import shear_ensemble, strain_steps, summarize, columns
p = float(sys.argv[1]); n = int(sys.argv[2])
g = strain_steps(0.5, 12)
for l_b in (0.2, 0.1, 0.05):
    t = time.time()
    res = shear_ensemble(np.nan, None, n, 1, g, lattice=dict(kind="fcc", cells=3, crosslinks="hinged", p=p), l_b=l_b)
    s = summarize(res)
    T = s["table"]
    c = columns(3)
    print(f"# fcc cells 3 hinged p={p} l_b={l_b}: {s['n_valid']}/{s['n_total']} ok {s['status']} {time.time()-t:.0f}s", flush=True)
    print(" ".join(f"{k:>10s}" for k in c))
    for row in T:
        print(" ".join(f"{v:10.4g}" for v in row), flush=True)
