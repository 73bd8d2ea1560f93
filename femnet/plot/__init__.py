"""Figures (matplotlib, an optional extra: ``pip install 'femnet[plot]'``)."""
