"""Cells pulling on networks: ensembles of active loads (layer 6, beside ``ensemble``).

- ``femnet.active.study``: the parameters of a run, network ``i`` and its loads
  (bond pairs, pairs across crosslinks, random pairs, cells, inclusions;
  contractile and extensile), one factorization per network, the measures of
  :mod:`femnet.analysis.active` at each force level (linear regime)
- ``femnet.active.store``: the HDF5 file (resumable, through the generic
  runner :func:`femnet.runs.runner.run_ensemble`) and its ensemble table
"""

from femnet.active.store import run_active
from femnet.active.study import make_active_params

__all__ = ["make_active_params", "run_active"]
