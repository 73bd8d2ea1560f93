"""The runs layer: the resumable runner and the results-file base every study uses.

:mod:`femnet.runs.runner` runs a study's per-network function into its store
(process pool or Dask, strict network order, atomic flushes, resume and
extend); :mod:`femnet.runs.store` is the base of the stores (the lock, the
bookkeeping, the checks on open).  It names no study: each study (disc
ensembles, Green's functions, active loads, shear runs) passes its own.
"""
