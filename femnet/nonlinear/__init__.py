"""Geometrically nonlinear (corotational) frames: elements, Newton solver, simple shear."""
