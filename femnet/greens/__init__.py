"""The wall-free Green's function: many point-force sources per periodic network.

``femnet.greens.sources``   source crosslinks, their axes and right-hand sides
                            (forces with the even counter-force, motor dipoles)
``femnet.greens.binning``   responses binned in each source's n-frame, minimum
                            image, into the disc ensembles' accumulators
``femnet.greens.runner``    parameters, networks, one factorization per network,
                            column-block solves; the run itself goes through
                            :func:`femnet.runs.runner.run_ensemble`

The decay forms fitted to the binned profiles are :mod:`femnet.analysis.fits`.

See ``docs/greens.md``.
"""

from femnet.greens.runner import greens_network, greens_result, make_greens_params, run_greens

__all__ = ["greens_network", "greens_result", "make_greens_params", "run_greens"]
