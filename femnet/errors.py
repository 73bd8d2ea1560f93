"""User-facing errors.

Anything raised as :class:`FemnetError` is reported by the command line as a
single line ``femnet: error: <message>`` with exit status 2, never as a
traceback.  Raise it for bad input and for results that cannot be trusted.

A message names the Python arguments it is about with :func:`arg`: printed
as it is it reads the argument's name, and the command line rewords it with
its flags (:meth:`FemnetError.worded`, one table per command).
"""

import re

#: how :func:`arg` marks an argument's name in a message (no text contains NUL)
_MARK = re.compile("\x00([^\x00]*)\x00")


def arg(name):
    """The Python argument ``name`` as a message names it (reworded by the
    command line, :meth:`FemnetError.worded`)."""
    return f"\x00{name}\x00"


class FemnetError(Exception):
    """Bad input or an untrustworthy result, explained in one line."""

    @property
    def arguments(self):
        """The Python arguments the message names (:func:`arg`)."""
        return tuple(_MARK.findall(self._message))

    @property
    def _message(self):
        return str(self.args[0]) if self.args else ""

    def worded(self, names):
        """The message with every argument called ``names.get(argument, argument)``."""
        return _MARK.sub(lambda m: names.get(m.group(1), m.group(1)), self._message)

    def prefixed(self, prefix):
        """The same error with ``prefix`` before its message (its arguments still marked)."""
        return type(self)(prefix + self._message)

    def __str__(self):
        return self.worded({})


class FloppyNetworkError(FemnetError):
    """The stiffness matrix is singular: the network has a zero-energy mode."""


class IllConditionedError(FemnetError):
    """A solve did not reach the required residual even after refinement."""


class NoSpanningClusterError(FemnetError):
    """A periodic generator found no cluster that wraps the box (below the
    percolation or rigidity threshold): an outcome of the draw that ensembles
    count, not bad input."""


def argument_namer(names=None):
    """``name(argument)``: how a message calls the Python argument, ``names``
    (dict: argument -> name) where given, else :func:`arg` (the command line's
    table rewords it)."""
    names = names or {}
    return lambda a: names[a] if a in names else arg(a)
