"""femnet: elastic response of 2D and 3D semiflexible filament networks (random, lattices and user-made).

Units throughout: filament length ``L = 1`` and filament stretching modulus
``mu = 1`` unless given otherwise.  Layers, in the order data flows:

``femnet.network``   random Mikado networks (disc and periodic), pruning
``femnet.problem``   any fibre network as a frame problem: files, supports, loads
``femnet.frame``     Euler-Bernoulli frame model: elements, crosslinks, assembly, loads
``femnet.solvers``   direct Cholesky (nested-dissection ordering) / SuperLU and AMG-CG, with residual checks
``femnet.nonlinear`` corotational frames, Newton with line search, periodic simple shear
``femnet.analysis``  mode decomposition, energy densities, affine moduli
``femnet.ensemble``, ``femnet.bulk``, ``femnet.greens``  disc ensembles, periodic moduli, the wall-free Green's function
``femnet.continuum`` scikit-fem continuum disc, Appendix and periodic Green's functions
``femnet.io``        npz / VTU files, atomic writes (HDF5 results: the ensemble and shear stores)
``femnet.bench``, ``femnet.plot``  benchmarks, figures and the pyvista viewer
``femnet.cli``       the ``femnet`` command line

Which layer may import which: ``tests/test_architecture.py`` (its table).
"""

__version__ = "0.2.0"

#: the documented entry points, imported on first use (``femnet --help`` stays fast)
_LAZY = {"Problem": "femnet.problem.model", "solve": "femnet.problem.linear"}


def __getattr__(name):
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'femnet' has no attribute {name!r}")


__all__ = ["Problem", "solve", "__version__"]
