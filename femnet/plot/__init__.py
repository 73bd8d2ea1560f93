"""Figures (matplotlib, an optional extra: ``pip install 'femnet[plot]'``) and the
pyvista viewer of solutions and VTU files (:mod:`~femnet.plot.view`, pyvista:
``pip install 'femnet[view]'``)."""
