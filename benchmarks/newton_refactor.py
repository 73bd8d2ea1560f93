"""Newton's tangents with and without CHOLMOD's analysis reused (docs/performance.md, issue 19).

One shear curve (L/l_c = 15, lambda/L = 0.191, box 2.5, seed 1, 4 elements per
segment, 12 geometric steps to 0.3) twice: with the analysis of the first
factorization reused by every later one (the default), and with a fresh
analysis for each (the reuse switched off); CPU, stage times, and the largest
relative difference of the curves.

    OMP_NUM_THREADS=1 python benchmarks/newton_refactor.py
"""
import time, numpy as np
import femnet.nonlinear.newton as nw
from femnet.timing import record
from femnet.nonlinear.shear import shear_run, strain_steps
strains = strain_steps(0.3, 12, 'log', 1e-3)
out = {}
for reuse in (True, False):
    orig = nw.Tangent._solver
    if not reuse:
        def _solver(self, M, name, opts, orig=orig):
            self.last = None
            return orig(self, M, name, opts)
        nw.Tangent._solver = _solver
    t = time.process_time()
    with record() as times:
        r = shear_run(15, (2.5, 2.5), 1, strains, lam=0.191, segment_elements=4)
    out[reuse] = r
    print("reuse", reuse, r.status, r.n_dof, f"cpu {time.process_time()-t:.1f}", {k: round(v, 2) for k, v in times.items()}, r.iterations.sum())
    nw.Tangent._solver = orig
for k in ("stress", "modulus", "normal_stress", "energy"):
    a, b = out[True].values[k], out[False].values[k]
    print(k, np.nanmax(np.abs(a[1:] / b[1:] - 1)))
