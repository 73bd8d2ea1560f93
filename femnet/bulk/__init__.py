"""Bulk elasticity of periodic networks, 2D and 3D.

:mod:`~femnet.bulk.strain` imposes a macroscopic strain through the periodic
images (Lees-Edwards generalised to any strain, 2D or 3D), :mod:`~femnet.bulk.tensor`
measures the full Voigt tensor of one network (3 x 3 from three strains in 2D,
6 x 6 from six in 3D) with one factorization, :mod:`~femnet.bulk.moduli` turns
a tensor into ``G, Y, nu, B`` (2D) or the isotropic ``G, K, E, nu`` and the
anisotropy (3D), and :mod:`~femnet.bulk.ensemble` runs ensembles.  Networks
come from :func:`femnet.network.periodic.make_periodic_network` (2D) and
:func:`femnet.network.rods3d.make_rod_network` (3D), or any periodic frame model.
"""

from femnet.bulk.ensemble import (COLUMNS, COLUMNS3, BulkResult, bulk_ensemble, bulk_lambda_scan, bulk_run,
                                  columns, summarize)
from femnet.bulk.moduli import anisotropy, isotropic_C, isotropic_projection, isotropic_tensor, moduli
from femnet.bulk.strain import (VOIGT_LABELS, imposed_displacements, strain_load, strain_projection,
                                strain_tensor, unit_strains)
from femnet.bulk.tensor import BulkSolution, affine_tensor, elastic_tensor

__all__ = ["COLUMNS", "COLUMNS3", "columns", "BulkResult", "BulkSolution", "bulk_ensemble",
           "bulk_lambda_scan", "bulk_run", "summarize", "elastic_tensor", "affine_tensor", "moduli",
           "isotropic_C", "isotropic_projection", "isotropic_tensor", "anisotropy", "strain_load",
           "strain_tensor", "strain_projection", "unit_strains", "VOIGT_LABELS", "imposed_displacements"]
