"""Continuum elasticity of a clamped 2D disc: closed forms (printed and verified) and a scikit-fem model."""
