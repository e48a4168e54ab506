"""Shared pieces of the command line: one-line errors, argparse types, exit codes."""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

EXIT_USAGE = 2
NM = 1e-9


class UsageError(Exception):
    """Bad command-line input; reported in one line with exit status 2."""


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors raise :class:`UsageError` (no usage block)."""

    def error(self, message: str):
        """Raise :class:`UsageError` with ``message`` instead of printing and exiting.

        Parameters
        ----------
        message : str
            What argparse found wrong.
        """
        raise UsageError(message)


#: what argparse must read as a (negative) value, not an option: -1e5, -.5, -inf, -nan
_NEGATIVE_NUMBER = re.compile(
    r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE
)


def accept_negative_numbers(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Make ``parser`` read ``-1e5``, ``-inf`` or ``-nan`` after an option as its value.

    argparse takes a word starting with ``-`` for an option unless it looks like a plain
    negative number (``-5``, ``-0.5``); with this, exponents and non-finite spellings count
    too, so :func:`number` sees them and refuses them with the option's range. Only for
    parsers none of whose options look like a negative number.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        A (sub)parser.

    Returns
    -------
    argparse.ArgumentParser
        The same parser.
    """
    parser._negative_number_matcher = _NEGATIVE_NUMBER
    return parser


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
    path = Path(value)
    try:
        is_file = path.exists() and not path.is_dir()
    except (OSError, ValueError) as exc:  # embedded NUL, name too long, ...
        raise argparse.ArgumentTypeError(f"{value!r} is not a usable path ({exc})") from None
    if is_file or not value:
        raise argparse.ArgumentTypeError(f"{value!r} must be a directory (new or existing)")
    return path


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
    """A one-line progress bar on standard error (silent when it is not a terminal).

    Parameters
    ----------
    total : int
        Number of steps.
    label : str
        Shown before the bar.
    """

    def __init__(self, total: int, label: str) -> None:
        import sys

        self.total = max(total, 1)
        self.label = label
        self.done = 0
        self.stream = sys.stderr
        self.enabled = self.stream.isatty()

    def step(self, text: str = "") -> None:
        """Advance by one and redraw.

        Parameters
        ----------
        text : str
            What just finished, shown after the bar.
        """
        self.done += 1
        if not self.enabled:
            return
        width = 30
        filled = round(width * self.done / self.total)
        bar = "#" * filled + "." * (width - filled)
        self.stream.write(f"\r{self.label} [{bar}] {self.done}/{self.total} {text[:40]:<40}")
        if self.done >= self.total:
            self.stream.write("\n")
        self.stream.flush()
