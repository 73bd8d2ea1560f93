"""The ``femnet`` command line: networks, problem files, linear and nonlinear solves,
ensembles and their modes, periodic moduli, the wall-free Green's function, large
shear, continuum references, benchmarks, plots and the pyvista viewer.

Each subcommand lives in its own module ``femnet.cli.<name>`` exposing
``add_parser(subparsers)`` and ``run(args) -> int``; modules import their heavy
dependencies inside ``run`` so that ``femnet --help`` stays fast.
"""

import argparse
import importlib
import re
import sys

from femnet import __version__
from femnet.errors import FemnetError

SUBCOMMANDS = ("demo", "network", "problem", "solve", "ensemble", "modes", "plot",
               "continuum", "bulk", "bench", "view", "shear", "greens", "active")


class Parser(argparse.ArgumentParser):
    """``argparse`` with usage errors as one line ``femnet: error: ...`` (exit status 2).

    Negative numbers in any notation (``-1e-3``, ``-.5``, ``-inf``) are values,
    not options, so that ``--l-b -1e-3`` is refused for its sign rather than
    reported as a missing argument.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse's own pattern knows only -1 and -1.5 (no femnet option looks like a number)
        self._negative_number_matcher = re.compile(
            r"^-(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)

    def error(self, message):
        cmd = self.prog.partition(" ")[2]
        hint = f" (femnet {cmd} --help)" if cmd else " (femnet --help)"
        self.exit(2, f"femnet: error: {message}{hint}\n")


def build_parser():
    parser = Parser(
        prog="femnet",
        description="Linear and nonlinear elastic response of 2D and 3D semiflexible filament "
                    "networks (random, lattices and user-made; nonlinear: 2D).")
    parser.add_argument("--version", action="version", version=f"femnet {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"femnet.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"femnet.cli.{name}":
                continue  # subcommand not built in this version
            raise
        module.add_parser(sub).set_defaults(_run=module.run)
    return parser


def main(argv=None):
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:   # --help, --version, usage errors (already printed)
        return exc.code if isinstance(exc.code, int) else 2
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return _quietly(args._run, args)
    except FemnetError as exc:
        print(f"femnet: error: {exc}", file=sys.stderr)
        return 2
    except MemoryError:
        # Only a command that has --solver is told to try it.
        hint = "--solver amg or a smaller problem" if hasattr(args, "solver") else "a smaller problem"
        print(f"femnet: error: out of memory (see femnet.guard for the estimates; try {hint})",
              file=sys.stderr)
        return 2
    except OSError as exc:
        if isinstance(exc, BrokenPipeError):
            return _closed_pipe()
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"femnet: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("femnet: interrupted", file=sys.stderr)
        return 130


def _quietly(run, args):
    """``run(args)`` with numpy's floating-point warnings off: results are checked
    for what overflows or underflows (one error line), never left to a warning."""
    import warnings

    import numpy as np
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return int(run(args) or 0)


def _closed_pipe():
    """Output piped into e.g. ``head``, which closed early: not an error."""
    import os
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


if __name__ == "__main__":
    sys.exit(main())
