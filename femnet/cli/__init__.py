"""The ``femnet`` command line.

Each subcommand lives in its own module ``femnet.cli.<name>`` exposing
``add_parser(subparsers)`` and ``run(args) -> int``; modules import their heavy
dependencies inside ``run`` so that ``femnet --help`` stays fast.
"""

import argparse
import importlib
import sys

from femnet import __version__
from femnet.errors import FemnetError

SUBCOMMANDS = ("demo", "network", "solve", "ensemble", "modes", "plot",
               "continuum", "bulk", "bench", "greens")


def build_parser():
    parser = argparse.ArgumentParser(
        prog="femnet",
        description="Linear elastic response of random semiflexible filament networks.")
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
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except FemnetError as exc:
        print(f"femnet: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("femnet: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # output piped into e.g. `head`, which closed early: not an error
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
