"""The ``nanostage`` command line: parses, validates, calls the API, maps errors to exit 2.

Bad input never shows a traceback: one line ``nanostage: error: ...`` naming the option
and the allowed range on standard error, exit status 2, nothing written. Each subcommand
lives in its own module with an ``add_parser(sub)`` that registers it.
"""

from __future__ import annotations

# Only what the signal handlers need is imported before main() runs: a Ctrl-C during the
# start-up must already meet them. The subcommands load in build_parser().
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from .._signals import Terminated, handle, raised, reported, reset, unraisable_hook
from ._common import EXIT_USAGE, UsageError

if TYPE_CHECKING:  # pragma: no cover
    import argparse

#: the subcommand modules, in the order of ``nanostage --help``
COMMANDS = (
    "_simulate",
    "_reproduce",
    "_tune",
    "_analyze",
    "_compare",
    "_sweep",
    "_friction_tour",
    "_estimate",
    "_identify",
    "_export",
)
#: each subcommand's name on the command line and its module (``tests/test_cli_latency.py``
#: holds it to what each module registers)
MODULES = {
    "simulate": "_simulate",
    "reproduce": "_reproduce",
    "tune": "_tune",
    "analyze": "_analyze",
    "compare": "_compare",
    "sweep": "_sweep",
    "friction-tour": "_friction_tour",
    "estimate": "_estimate",
    "identify": "_identify",
    "export-c": "_export",
}

__all__ = [
    "EXIT_SIGINT",
    "EXIT_SIGTERM",
    "EXIT_USAGE",
    "UsageError",
    "build_parser",
    "main",
    "run",
]

#: what ``nanostage --help`` opens with
DESCRIPTION = (
    "nanostage: precision motion control of friction-dominated positioning stages.\n\n"
    "Simulates one axis of a nanopositioning stage (voice-coil drive, ball-bearing guides,\n"
    "laser interferometer) under PID control with and without a Kalman friction observer,\n"
    "reproduces the founding paper's study, tunes the observer, and estimates and\n"
    "identifies friction from measured logs. Lengths in nm on the command line, SI in files."
)
#: what it closes with
EPILOG = (
    "examples:\n"
    "  nanostage simulate --observer kalman          # one run: summary.json, trace, plot\n"
    "  nanostage reproduce --out reproduction        # the paper's study and report.html\n"
    "  nanostage identify log.csv --position-unit nm # mass and friction from a log\n"
    "  nanostage CMD --help                          # every option of CMD, with defaults"
)

#: exit statuses of a run ended by a signal: 128 + the signal's number, as a shell reports
EXIT_SIGINT = 128 + signal.SIGINT
EXIT_SIGTERM = 128 + signal.SIGTERM


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser of ``nanostage`` with its subcommands.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments it will parse. When they start with a subcommand's name, only that
        subcommand is registered: registering one imports what its options list (the
        compensator kinds, the presets, the studies' defaults), and a run of ``nanostage
        simulate`` need not import what ``reproduce`` or ``sweep`` would. Anything else
        (``--help``, ``--version``, a misspelt name, nothing) gets every subcommand, so
        ``nanostage --help`` and its errors list them all.

    Returns
    -------
    argparse.ArgumentParser
        Parser whose ``error`` raises :class:`UsageError` instead of exiting.
    """
    import argparse
    import importlib

    from ._common import Parser

    class Version(argparse.Action):
        """``--version``: the version is read (importlib.metadata, ~40 ms) only when asked."""

        def __call__(self, parser, namespace, values, option_string=None):
            from .._version import __version__

            print(f"nanostage {__version__}")  # on standard output, as argparse's own
            parser.exit()

    parser = Parser(prog="nanostage", description=DESCRIPTION, epilog=EPILOG)
    parser.add_argument(
        "--version",
        action=Version,
        nargs=0,
        default=argparse.SUPPRESS,
        help="show program's version number and exit",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    first = argv[0] if argv else None
    modules = (MODULES[first],) if first in MODULES else COMMANDS
    for name in modules:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None, *, program: bool = False) -> int:
    """Run ``nanostage`` with ``argv`` (``sys.argv[1:]`` if omitted).

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments without the program name.
    program : bool
        Running as the ``nanostage`` program (:func:`run`): on the way out SIGINT and
        SIGTERM are ignored (the run is over, its folder published) instead of restored,
        so a late signal cannot turn a finished run into a killed one.

    Returns
    -------
    int
        Exit status: 0 on success, 2 on bad input, 130 after SIGINT (Ctrl-C), 143 after
        SIGTERM (``EXIT_SIGINT``, ``EXIT_SIGTERM``).
    """
    # the handlers first: a Ctrl-C during the imports below ends in one line too
    previous, previous_hook = {}, sys.unraisablehook
    reset()
    if threading.current_thread() is threading.main_thread():
        previous = {s: signal.signal(s, handle) for s in (signal.SIGINT, signal.SIGTERM)}
        sys.unraisablehook = unraisable_hook
    try:
        _agg_backend()
        argv = sys.argv[1:] if argv is None else list(argv)
        parser = build_parser(argv)
        args = parser.parse_args(argv)
        func: Callable[[argparse.Namespace], int] = args.func
        return func(args)
    except KeyboardInterrupt:
        return _interrupted(program, signal.SIGINT)
    except Terminated:
        return _interrupted(program, signal.SIGTERM)
    except (UsageError, ValueError) as exc:
        if raised() is not None:
            return _interrupted(program)
        print(f"nanostage: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        if raised() is not None:  # a signal that surfaced as another error
            return _interrupted(program)
        where = getattr(exc, "filename", None) or ""
        text = _one_line(f"cannot write {where}: {exc.strerror or exc}")
        print(f"nanostage: error: {text}", file=sys.stderr)
        return EXIT_USAGE
    except BaseException:
        # a signal a C extension turned into another exception (e.g. an import failing with
        # ImportError while the signal landed in it): still the signal's one line
        if raised() is not None:
            return _interrupted(program)
        raise
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_IGN if program else handler)
        if previous and not program:
            sys.unraisablehook = previous_hook


def _agg_backend() -> None:
    """Figures are drawn off-screen (Agg) whatever backend the user's setup names; without
    importing matplotlib here (~0.15 s) for commands that draw nothing."""
    import os

    # read by matplotlib when it is first imported (its rcParams["backend"])
    os.environ["MPLBACKEND"] = "Agg"
    use = getattr(sys.modules.get("matplotlib"), "use", None)
    if use is not None:  # imported already (a program calling main())
        use("Agg")


def _one_line(message: object) -> str:
    """``message`` on one line: a newline or carriage return typed into a value (a TOML
    key, a file name) is shown escaped."""
    return str(message).replace("\r", "\\r").replace("\n", "\\n")


def _interrupted(program: bool, signum: int | None = None) -> int:
    """Report the signal that ended the run (``signum``, else the one raised), in one
    line; its exit status."""
    reported()
    _settle(program)
    if (signum or raised()) == signal.SIGINT:
        print("nanostage: interrupted (SIGINT)", file=sys.stderr)
        return EXIT_SIGINT
    print("nanostage: terminated (SIGTERM)", file=sys.stderr)
    return EXIT_SIGTERM


def _settle(program: bool) -> None:
    """A signal is being reported: as the program, ignore any further one from now on."""
    if program and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _openblas_sleeps() -> None:
    """OpenBLAS's threads sleep as soon as a call ends instead of spinning (read when
    numpy and SciPy load their OpenBLAS, so set before either is imported).

    By default each thread busy-waits about 2^28 cycles (~0.1 s) after every threaded
    call; on two cores shared with the command's own worker processes that spinning cost
    `nanostage identify` about 0.9 s of CPU (mean 7.10 s against 8.00 s with the default
    28, four runs each: ``benchmarks/bench_identify_phases.py --runs 4 --compare-env
    OPENBLAS_THREAD_TIMEOUT=28``, load average 3.5). The work is split between the
    threads as before, so every result is the same bits; a value the user set is kept.
    """
    import os

    os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", "4")  # OpenBLAS's least: 2^4 cycles


def run() -> int:
    """The ``nanostage`` program: :func:`main` on ``sys.argv[1:]``, then the process ends.

    Once the output is flushed the process ends at once (``os._exit``) with the exit
    status, without the interpreter's teardown; it returns only where that teardown is
    wanted: under a profiler or tracer (``python -m cProfile``, coverage), or when a
    standard stream cannot be flushed (the interpreter then reports it).

    Returns
    -------
    int
        The exit status.
    """
    _openblas_sleeps()
    try:
        status = main(sys.argv[1:], program=True)
    except KeyboardInterrupt:  # a second signal while the first was being reported
        status = EXIT_SIGINT
    except Terminated:
        status = EXIT_SIGTERM
    import os

    if sys.getprofile() is not None or sys.gettrace() is not None:
        return status  # a profiler or coverage writes its data in the teardown
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # a closed or broken stream: the interpreter reports it
        return status
    # the run is over: its folders are published, its files closed, its worker processes
    # joined. Leave now: after a signal, before the interpreter's own shutdown (which
    # restores default signal handling) can meet a late one; after a run, because that
    # shutdown (tearing down numba's, SciPy's and matplotlib's modules) took 0.17 s of a
    # warm 4 s `simulate` and nothing in it is the run's
    os._exit(status)
