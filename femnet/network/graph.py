"""The graph steps of :mod:`femnet.frame.graph`, under the name ``femnet.nonlinear.refine`` imports."""

from femnet.frame.graph import component_labels  # noqa: F401
