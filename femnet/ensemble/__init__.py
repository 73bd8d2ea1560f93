"""Ensembles of random disc networks: the paper's averaged measurements.

- ``femnet.ensemble.grid``: per-network polar/Cartesian/energy accumulators
- ``femnet.ensemble.store``: the HDF5 results file (atomic, resumable)
- ``femnet.ensemble.runner``: the disc ensemble's parameters, networks and
  per-network accumulators, run by the one runner (:mod:`femnet.runs.runner`)
- ``femnet.ensemble.analysis``: modes, energy density, stretching fraction,
  decay lengths, all with batch-jackknife errors
"""

from femnet.ensemble.grid import Grid, bin_response, response_tensor
from femnet.ensemble.runner import make_network, make_params, network_seed, run_ensemble
from femnet.ensemble.store import Store

__all__ = ["Grid", "Store", "bin_response", "response_tensor", "make_network",
           "make_params", "network_seed", "run_ensemble", "load_results"]


def load_results(path):
    """An :class:`~femnet.ensemble.analysis.Ensemble` view of a results file."""
    from femnet.ensemble.analysis import Ensemble
    return Ensemble.load(path)
