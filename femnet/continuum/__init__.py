"""Continuum elasticity of a clamped 2D disc: closed forms (printed and verified) and a scikit-fem model.

3D: :func:`~femnet.continuum.greens3d.periodic_greens3d`, the periodic
Green's function of an isotropic solid, and the Kelvin solution
:func:`~femnet.continuum.greens3d.kelvin3d`.
"""

from femnet.continuum.greens3d import kelvin3d, periodic_greens3d

__all__ = ["kelvin3d", "periodic_greens3d"]
