"""femnet: linear elastic response of random semiflexible filament networks.

Units throughout: filament length ``L = 1`` and filament stretching modulus
``mu = 1`` unless given otherwise.  Layers, in the order data flows:

``femnet.network``   random Mikado networks (disc and periodic), pruning
``femnet.frame``     hinged Euler-Bernoulli frame model: elements, assembly, loads
``femnet.solvers``   direct Cholesky / SuperLU and AMG-CG, with residual checks
``femnet.analysis``  mode decomposition, energy densities, affine moduli
``femnet.continuum`` scikit-fem continuum disc, Appendix Green's functions
``femnet.io``        npz / HDF5 / VTU files
``femnet.cli``       the ``femnet`` command line
"""

__version__ = "0.1.0"
