"""User-facing errors.

Anything raised as :class:`FemnetError` is reported by the command line as a
single line ``femnet: error: <message>`` with exit status 2, never as a
traceback.  Raise it for bad input and for results that cannot be trusted.
"""


class FemnetError(Exception):
    """Bad input or an untrustworthy result, explained in one line."""


class FloppyNetworkError(FemnetError):
    """The stiffness matrix is singular: the network has a zero-energy mode."""


class IllConditionedError(FemnetError):
    """A solve did not reach the required residual even after refinement."""


class NoSpanningClusterError(FemnetError):
    """A periodic generator found no cluster that wraps the box (below the
    percolation or rigidity threshold): an outcome of the draw that ensembles
    count, not bad input."""


def argument_namer(names=None):
    """``name(arg)``: how a message calls the Python argument ``arg``.

    Library functions word their errors with their own argument names; a
    caller with other names for them (the command line, its flags) passes
    ``names`` (dict: argument -> name, e.g. ``{"steps": "--steps"}``).
    """
    names = names or {}
    return lambda arg: names.get(arg, arg)
