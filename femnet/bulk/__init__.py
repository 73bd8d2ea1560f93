"""Bulk elasticity of periodic networks.

:mod:`~femnet.bulk.strain` imposes a macroscopic strain through the periodic
images (Lees-Edwards generalised to any 2D strain), :mod:`~femnet.bulk.tensor`
measures the full Voigt tensor of one network from three strains with one
factorization, :mod:`~femnet.bulk.moduli` turns a tensor into ``G, Y, nu, B``,
and :mod:`~femnet.bulk.ensemble` runs ensembles.  Networks come from
:func:`femnet.network.periodic.make_periodic_network`.
"""

from femnet.bulk.ensemble import COLUMNS, BulkResult, bulk_ensemble, bulk_lambda_scan, bulk_run, summarize
from femnet.bulk.moduli import isotropic_C, moduli
from femnet.bulk.strain import imposed_displacements, strain_load, strain_tensor
from femnet.bulk.tensor import BulkSolution, elastic_tensor

__all__ = ["COLUMNS", "BulkResult", "BulkSolution", "bulk_ensemble", "bulk_lambda_scan", "bulk_run", "summarize",
           "elastic_tensor", "moduli", "isotropic_C", "strain_load", "strain_tensor",
           "imposed_displacements"]
