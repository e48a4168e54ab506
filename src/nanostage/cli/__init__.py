"""The ``nanostage`` command line: parses, validates, calls the API, maps errors to exit 2.

Bad input never shows a traceback: one line ``nanostage: error: ...`` naming the option
and the allowed range on standard error, exit status 2, nothing written. Each subcommand
lives in its own module with an ``add_parser(sub)`` that registers it.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from . import _estimate, _friction_tour, _identify, _reproduce, _simulate, _tune
from ._common import EXIT_USAGE, Parser, UsageError

COMMANDS = (_simulate, _reproduce, _tune, _friction_tour, _estimate, _identify)

__all__ = ["EXIT_USAGE", "UsageError", "build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``nanostage`` with its subcommands.

    Returns
    -------
    argparse.ArgumentParser
        Parser whose ``error`` raises :class:`UsageError` instead of exiting.
    """
    from .._version import __version__

    parser = Parser(prog="nanostage", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"nanostage {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``nanostage`` with ``argv`` (``sys.argv[1:]`` if omitted).

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments without the program name.

    Returns
    -------
    int
        Exit status: 0 on success, 2 on bad input.
    """
    import matplotlib

    matplotlib.use("Agg")
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        func: Callable[[argparse.Namespace], int] = args.func
        return func(args)
    except (UsageError, ValueError) as exc:
        print(f"nanostage: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        where = getattr(exc, "filename", None) or ""
        print(f"nanostage: error: cannot write {where}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
