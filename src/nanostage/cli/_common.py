"""Shared pieces of the command line: one-line errors, argparse types, exit codes, help.

Every subcommand registers itself with :func:`add_command` (a description and at least
one example, shown by ``nanostage CMD --help``) and gives every option a help text with
its unit; :class:`HelpFormatter` appends each option's default, so ``--help`` always shows
it (``tests/test_cli.py`` walks every subcommand and holds each option to this).
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Sequence
from pathlib import Path

EXIT_USAGE = 2
NM = 1e-9


class UsageError(Exception):
    """Bad command-line input; reported in one line with exit status 2."""


class _AnyNumber:
    """argparse's test for "this word is a negative number, not an option": its own knows
    only ``-1`` and ``-1.5``; here every text that ``float`` reads (``-1e5``, ``-inf``,
    ``-.5``) is a value, so it reaches the option's type and is refused by its range."""

    @staticmethod
    def match(text: str) -> bool:
        try:
            float(text)
        except ValueError:
            return False
        return True


def show_default(value) -> str:
    """A default as ``--help`` shows it: ``10000000`` not ``10000000.0``, ``off`` for False.

    Parameters
    ----------
    value : object
        The option's default.

    Returns
    -------
    str
        The text.
    """
    if value is False:
        return "off"
    if value is True:
        return "on"
    if isinstance(value, float) and math.isfinite(value):
        return f"{value:.10g}" if abs(value) < 1e15 else f"{value:g}"
    return str(value)


_SAYS_DEFAULT = re.compile(r"\(default\b|\bdefault:|\bdefault \d", re.IGNORECASE)


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the description's and examples' line breaks; appends each option's default.

    An option whose help already says its default (the word "default") is left as it is:
    that is how an option without a fixed default (``None``) says what happens without it.
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if not action.option_strings or action.default is argparse.SUPPRESS:
            return text
        if _SAYS_DEFAULT.search(text) or action.default is None:
            return text
        shown = show_default(action.default).replace("%", "%%")
        return f"{text} (default: {shown})"


def add_command(
    sub,
    name: str,
    *,
    help: str,
    description: str,
    examples: Sequence[str],
) -> argparse.ArgumentParser:
    """Register a subcommand with a one-line help, a description and examples.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommand registry of the main parser.
    name : str
        The subcommand (``nanostage NAME``).
    help : str
        One line for ``nanostage --help``.
    description : str
        What it does and writes, for ``nanostage NAME --help``.
    examples : sequence of str
        Command lines (each optionally followed by ``  # what it does``); at least one.

    Returns
    -------
    argparse.ArgumentParser
        The subcommand's parser (a :class:`Parser` with :class:`HelpFormatter`).
    """
    if not examples:
        raise ValueError(f"subcommand {name!r}: give at least one example")
    epilog = "examples:\n" + "\n".join(f"  {line}" for line in examples)
    return sub.add_parser(
        name,
        help=help,
        description=description,
        epilog=epilog,
        formatter_class=HelpFormatter,
    )


def add_seed(parser: argparse.ArgumentParser) -> None:
    """The ``--seed`` option every simulating command has.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument(
        "--seed",
        type=number(0, 2**32 - 1, integer=True),
        default=0,
        help="noise seed, an integer in [0, 2^32 - 1]: the same seed gives the same results",
    )


def add_out(parser: argparse.ArgumentParser, default: str, what: str) -> None:
    """The ``--out`` option: the output folder, new or written by an earlier run.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    default : str
        The folder used without ``--out`` (relative to the working directory).
    what : str
        What is written there, for the help text.
    """
    parser.add_argument(
        "--out",
        type=out_dir,
        default=Path(default),
        metavar="DIR",
        help=f"output folder for {what}; must be new, empty or written by an earlier run "
        "(it is replaced whole)",
    )


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors raise :class:`UsageError` (no usage block).

    Every negative number is a value, not an option: argparse's own rule knows only
    ``-1`` and ``-1.5``, so ``--distance-nm -1e5`` or ``--x -inf`` were read as options.
    """

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)
        # no option of nanostage looks like a number, so this is safe
        self._negative_number_matcher = _AnyNumber()

    def error(self, message: str):
        """Raise :class:`UsageError` with ``message`` instead of printing and exiting.

        Parameters
        ----------
        message : str
            What argparse found wrong.
        """
        raise UsageError(message)


def number(low: float, high: float, *, low_open: bool = False, integer: bool = False):
    """An argparse type: a finite number in ``[low, high]`` (``(low, high]`` if open)."""
    left = "(" if low_open else "["

    def parse(text: str) -> float | int:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        bad = not math.isfinite(value) or value > high or value < low
        bad = bad or (low_open and value == low)
        if integer and not bad and not value.is_integer():
            bad = True
        if bad:
            kind = "an integer" if integer else "a number"
            raise argparse.ArgumentTypeError(
                f"must be {kind} in {left}{low:g}, {high:g}], got {text!r}"
            )
        return int(value) if integer else value

    return parse


def out_dir(value: str) -> Path:
    """An argparse type: an output folder a run may publish into (see
    :func:`nanostage.io.check_output_folder`: new, empty, or one an earlier run wrote)."""
    from ..io import check_output_folder

    if not value:
        raise argparse.ArgumentTypeError("must be a folder, got ''")
    try:
        return check_output_folder(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def existing_file(value: str) -> Path:
    path = Path(value)
    try:
        ok = path.is_file()
    except (OSError, ValueError):
        ok = False
    if not ok:
        raise argparse.ArgumentTypeError(f"{value!r} is not a readable file")
    return path


class Progress:
    """Progress on standard error: a one-line bar on a terminal, plain lines otherwise.

    On a pipe or in a log file (not a terminal) each step prints one line
    ``label 3/27: text`` at once (flushed), at most one a second but always the last, so
    a long run shows it is alive without flooding the log.

    Parameters
    ----------
    total : int
        Number of steps.
    label : str
        Shown before the bar.
    """

    #: least time between two plain lines (s)
    LINE_INTERVAL_S = 1.0

    def __init__(self, total: int, label: str) -> None:
        import sys

        self.total = max(total, 1)
        self.label = label
        self.done = 0
        self.stream = sys.stderr
        self.enabled = self.stream.isatty()
        self._last = -math.inf

    def step(self, text: str = "") -> None:
        """Advance by one and redraw.

        Parameters
        ----------
        text : str
            What just finished, shown after the bar.
        """
        import time

        self.done += 1
        if not self.enabled:
            now = time.monotonic()
            if self.done >= self.total or now - self._last >= self.LINE_INTERVAL_S:
                self._last = now
                self.stream.write(f"{self.label} {self.done}/{self.total}: {text}\n")
                self.stream.flush()
            return
        width = 30
        filled = round(width * self.done / self.total)
        bar = "#" * filled + "." * (width - filled)
        self.stream.write(f"\r{self.label} [{bar}] {self.done}/{self.total} {text[:40]:<40}")
        if self.done >= self.total:
            self.stream.write("\n")
        self.stream.flush()

    def note(self, text: str) -> None:
        """One line of what is being done now (e.g. a stage of a pipeline), flushed.

        Parameters
        ----------
        text : str
            The line.
        """
        if self.enabled and 0 < self.done < self.total:
            self.stream.write("\n")
        self.stream.write(f"{self.label}: {text}\n")
        self.stream.flush()


def file_link(path) -> str:
    """A ``file://`` URL of ``path`` (absolute), which terminals show as a link.

    Parameters
    ----------
    path : str or pathlib.Path
        A file.

    Returns
    -------
    str
        The URL.
    """
    return Path(path).resolve().as_uri()


def add_preset_option(parser) -> None:
    """Add ``--preset NAME`` (a named stage with its PID design, :mod:`nanostage.presets`).

    With it the stage and the PID design (crossover, integral ratio, nonlinear gain) come
    from the preset; ``--stage`` is refused beside it; ``--plant`` and an explicit
    ``--bandwidth-hz`` still apply. Read it with :func:`load_stages` and
    :func:`pid_design`.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    from .. import presets

    parser.add_argument(
        "--preset",
        choices=presets.names(),
        default=None,
        help="named stage and PID design instead of --stage (default: none, i.e. "
        "Stage.default() with the 80 Hz PID); paper-calibrated: fitted to the paper's "
        "PID-only results, docs/calibration.md",
    )


def _preset(args):
    from .. import presets

    name = getattr(args, "preset", None)
    return None if name is None else presets.load(name)


def pid_design(args, default_bandwidth_hz: float = 80.0) -> tuple[float, dict]:
    """The PID crossover and the further :meth:`PID.for_stage` options the options ask for.

    ``--bandwidth-hz`` if given, else the ``--preset``'s crossover, else
    ``default_bandwidth_hz``; the options (integral ratio, phase margin, nonlinear gain)
    are the preset's, none without one.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options, possibly with ``preset`` and ``bandwidth_hz``.
    default_bandwidth_hz : float
        Crossover without either (Hz).

    Returns
    -------
    tuple
        ``(bandwidth_hz, options)``; ``PID.for_stage(stage, bandwidth_hz, **options)``.
    """
    loaded = _preset(args)
    options: dict = {}
    bandwidth = default_bandwidth_hz
    if loaded is not None:
        pid = dict(loaded[1])
        bandwidth = pid.pop("bandwidth_hz")
        options = pid
    given = getattr(args, "bandwidth_hz", None)
    return (bandwidth if given is None else given), options


def stage_label(args) -> str:
    """Name of the nominal stage for reports: the preset's, ``"stage"`` for a
    ``--stage`` file, else ``"default"``."""
    if getattr(args, "preset", None):
        return args.preset
    return "stage" if getattr(args, "stage", None) else "default"


def load_stages(args) -> tuple:
    """The nominal stage (``--stage``, the controller's design model) and the simulated
    plant (``--plant``, default: the same), checked against each other and against
    ``--bandwidth-hz`` where the command has it.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options with ``stage``, ``plant`` and possibly ``preset`` (then the
        nominal stage is the preset's, see :func:`add_preset_option`) and
        ``bandwidth_hz``.

    Returns
    -------
    tuple of Stage
        ``(stage, plant)``.

    Raises
    ------
    UsageError
        A plant at another control rate, or a crossover the tuning rule cannot reach on
        the stage (the message gives the stage's real range).
    """
    from ..control import PID
    from ..stage import Stage

    loaded = _preset(args)
    if loaded is not None and args.stage:
        raise UsageError(
            f"--stage and --preset exclude each other (the preset {args.preset} is a stage), "
            f"got --stage {args.stage}"
        )
    if loaded is not None:
        stage = loaded[0]
    else:
        stage = Stage.from_toml(args.stage) if args.stage else Stage.default()
    plant = Stage.from_toml(args.plant) if getattr(args, "plant", None) else stage
    if plant.control_rate != stage.control_rate:
        raise UsageError(
            f"--plant control_rate must equal the --stage one ({stage.control_rate:g} Hz: "
            f"the controller runs at its own rate), got {plant.control_rate:g} Hz"
        )
    bandwidth = pid_design(args)[0] if hasattr(args, "bandwidth_hz") else None
    if bandwidth is not None:
        low, high = PID.min_bandwidth_hz(stage), PID.max_bandwidth_hz(stage)
        if not low <= bandwidth <= high:
            mode = getattr(stage, "mode", None)
            why = "" if mode is None else f" and its structural mode at {mode.frequency:g} Hz"
            raise UsageError(
                f"--bandwidth-hz must be in [{low:.3g}, {high:.4g}] Hz for this --stage "
                f"(phase margin 45 deg{why}: PID.min_bandwidth_hz .. PID.max_bandwidth_hz), "
                f"got {bandwidth:g}"
            )
    return stage, plant
