"""``nanostage estimate``: velocity and friction over a measured log (observer + smoother).

Also the log options shared with ``nanostage identify`` (:func:`add_log_arguments`,
:func:`load_log_from_args`).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
from collections.abc import Iterator
from pathlib import Path

from ..io.logs import FORCE_SCALE_RANGE
from ..stage import FORCE_CONSTANT_RANGE, MASS_RANGE
from ._common import UsageError, add_command, add_out, existing_file, number

FORMATS = ("auto", "csv", "mat", "parquet")


def _scale(text: str) -> float | str:
    """``--force-scale``: a drive gain of magnitude in [1e-6, 1e6], or the name of a
    scalar variable of a .mat file."""
    try:
        value = float(text)
    except ValueError:
        if text.isidentifier():
            return text
        raise argparse.ArgumentTypeError(
            f"expected a number or a .mat scalar variable name, got {text!r}"
        ) from None
    low, high = FORCE_SCALE_RANGE
    if not (math.isfinite(value) and low <= abs(value) <= high):
        raise argparse.ArgumentTypeError(
            f"must be a drive gain of magnitude in [{low:g}, {high:g}] (N per unit of the "
            f"force column), got {text!r}"
        )
    return value


def open_fraction(text: str) -> float:
    """An argparse type: a number in the open interval (0, 1)."""
    try:
        value = number(0, 1, low_open=True)(text)
    except argparse.ArgumentTypeError:
        value = math.nan
    if not 0 < value < 1:
        raise argparse.ArgumentTypeError(f"must be a number in (0, 1), got {text!r}")
    return value


#: volts: an analogue drive command spans at most +-10 V
COMMAND_RANGE = 10.0


def command_signal_warning(args: argparse.Namespace, log) -> str | None:
    """A sentence if the force column may be a command voltage taken as newtons.

    The fit cannot tell volts from newtons (every identified value scales with the
    column), so the options and the column's range decide: a force column read without
    ``--force-scale`` and ``--force-unit`` that stays within the +-10 V of an analogue
    drive command. ``--force-scale 1`` says the column is in newtons and silences it.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options.
    log : Log
        The log they loaded.

    Returns
    -------
    str or None
        The warning, or None.
    """
    from ..io.logs import read_scalars

    if log.input_kind != "force" or args.force_scale is not None or args.force_unit != "N":
        return None
    peak = float(max(abs(log.force.min()), abs(log.force.max())))
    if peak > COMMAND_RANGE:
        return None
    scalars: dict[str, float] = {}
    with contextlib.suppress(ValueError):  # it was read a moment ago; a hint, not a need
        scalars = read_scalars(args.log, None if args.format == "auto" else args.format)
    known = ", ".join(f"{k} = {v:.4g}" for k, v in list(scalars.items())[:6])
    return (
        f"{Path(args.log).name}: the force column {args.force_column or 'force'!r} stays "
        f"within +-{peak:.3g}, as a drive command in volts would, and no --force-scale was "
        "given, so it is taken as N; give the drive gain (N per unit) with --force-scale"
        + (f" (scalars of the file: {known})" if known else "")
        + ", or --force-scale 1 if the column is a force in N"
    )


def print_warnings(sentences) -> None:
    """Print the plausibility warnings that are not None as ONE line on standard error.

    Parameters
    ----------
    sentences : iterable of str or None
        The checks' findings.
    """
    import sys

    found = [s for s in sentences if s]
    if found:
        print("nanostage: warning: " + "; ".join(found), file=sys.stderr)


#: the ranges of --mass and --force-constant: those a Stage accepts
mass_kg = number(*MASS_RANGE)
force_constant_n_per_a = number(*FORCE_CONSTANT_RANGE)


@contextlib.contextmanager
def about(what: str) -> Iterator[None]:
    """Report an analysis error as bad input of ``what`` (the log file, an option).

    Parameters
    ----------
    what : str
        Prefix naming what the user gave, e.g. the log's file name.

    Yields
    ------
    None
    """
    try:
        yield
    except ValueError as exc:
        text = str(exc)
        raise UsageError(text if text.startswith(what) else f"{what}: {text}") from None


def add_log_arguments(parser: argparse.ArgumentParser, *, positional: bool = True) -> None:
    """The log file and its column mapping and units.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    positional : bool
        Add the ``LOG`` positional argument.
    """
    from ..io.logs import CURRENT_UNITS, FORCE_UNITS, POSITION_UNITS, TIME_UNITS

    if positional:
        parser.add_argument(
            "log", metavar="LOG", type=existing_file, help="CSV, MATLAB .mat or Parquet log"
        )
    g = parser.add_argument_group("log columns and units")
    g.add_argument(
        "--format", choices=FORMATS, default="auto", help="file format (default: from the suffix)"
    )
    g.add_argument("--time-column", default="t", help="time column (default: t)")
    g.add_argument(
        "--position-column", default="position", help="position column (default: position)"
    )
    drive = g.add_mutually_exclusive_group()
    drive.add_argument("--force-column", help="drive force column (default: force)")
    drive.add_argument("--current-column", help="motor current column (default: current)")
    g.add_argument("--reference-column", help="reference position column (default: none, not read)")
    g.add_argument(
        "--time-unit", choices=list(TIME_UNITS), default="s", help="unit of the time column"
    )
    g.add_argument(
        "--position-unit",
        choices=list(POSITION_UNITS),
        default="m",
        help="unit of the position and reference columns",
    )
    g.add_argument(
        "--force-unit",
        choices=list(FORCE_UNITS),
        default="N",
        help="unit of the force column (after --force-scale)",
    )
    g.add_argument(
        "--current-unit",
        choices=list(CURRENT_UNITS),
        default="A",
        help="unit of the current column",
    )
    g.add_argument(
        "--force-scale",
        type=_scale,
        default=None,
        help="gain applied to the force column, e.g. a drive gain in N/V (EMPS: 35.15), or "
        "the name of a scalar variable of a .mat file holding it (EMPS: gtau) (default: 1; "
        "a log in volts without it gives forces, and a mass, off by the drive gain)",
    )
    g.add_argument(
        "--time-tolerance",
        type=open_fraction,
        default=0.01,
        help="allowed deviation of a sample step from the median, as a fraction in (0, 1) "
        "(default 0.01)",
    )


def load_log_from_args(args: argparse.Namespace, path: Path | None = None):
    """The :class:`~nanostage.io.Log` the options describe (``path`` overrides ``LOG``).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options of :func:`add_log_arguments`.
    path : pathlib.Path, optional
        Another file read with the same mapping (e.g. ``--validate``).

    Returns
    -------
    Log
        The log in SI units.
    """
    from ..io import load_log

    return load_log(
        path or args.log,
        time_column=args.time_column,
        position_column=args.position_column,
        force_column=args.force_column,
        current_column=args.current_column,
        reference_column=args.reference_column,
        time_unit=args.time_unit,
        position_unit=args.position_unit,
        force_unit=args.force_unit,
        current_unit=args.current_unit,
        force_scale=1.0 if args.force_scale is None else args.force_scale,
        file_format=None if args.format == "auto" else args.format,
        time_tolerance=args.time_tolerance,
    )


def observer_config_from_args(args: argparse.Namespace):
    """The ``--observer-config`` file as an :class:`ObserverConfig`, or None."""
    from ..compensators.config import ObserverConfig

    if args.observer_config is None:
        return None
    with about(f"--observer-config {args.observer_config}"):
        return ObserverConfig.from_toml(args.observer_config)


def force_constant_for(log, value: float | None) -> float | None:
    """Check ``--force-constant`` against the log's input kind."""
    if log.input_kind == "current" and value is None:
        raise UsageError("--force-constant (N/A) is required for a log of motor current")
    if log.input_kind == "force" and value not in (None, 1.0):
        raise UsageError(
            f"--force-constant applies to a current log; this log's input is a force "
            f"(leave it out), got {value:g}"
        )
    return value


def _cmd_estimate(args: argparse.Namespace) -> int:
    from .._version import __version__
    from ..identify.estimate import estimate
    from ..identify.figures import plot_friction_time, plot_presliding, plot_stribeck
    from ..identify.plausibility import inertia_against_drive
    from ..io import atomic_write_text, staged_directory

    log = load_log_from_args(args)
    k = force_constant_for(log, args.force_constant)
    config = observer_config_from_args(args)
    with about(Path(args.log).name):
        est = estimate(log, args.mass, k, config)
    findings = [command_signal_warning(args, log), inertia_against_drive(est)]
    summary = {"nanostage_version": __version__, **est.summary()}
    figures = {}
    try:
        figures["friction_time.png"] = plot_friction_time(est)
        figures["stribeck.png"] = plot_stribeck(est)
        figures["presliding.png"] = plot_presliding(est)
        with staged_directory(args.out) as out:
            est.write_csv(out / "estimate.csv")
            atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
            est.config.to_toml(out / "observer.toml")
            for name, fig in figures.items():
                fig.savefig(out / name, dpi=110)
    finally:
        for fig in figures.values():
            fig.clear()  # pyplot-free figures: nothing to close
    print_warnings(findings)
    print(
        f"{log.source}: {log.n_samples} samples at {1 / log.period:g} Hz; friction RMS "
        f"{summary['friction_smoothed_rms_n']:.4g} N (smoothed), {summary['reversals']} reversals"
    )
    print(f"wrote {args.out}/estimate.csv, summary.json, observer.toml, " + ", ".join(figures))
    return 0


def add_parser(sub) -> None:
    """Register ``nanostage estimate`` on the subparsers ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommand registry of the main parser.
    """
    p = add_command(
        sub,
        "estimate",
        help="velocity and friction over a measured log: Kalman observer and RTS smoother",
        description=(
            "Runs the Kalman friction observer over a measured log (CSV, MATLAB .mat or\n"
            "Parquet; columns and units as declared) and the Rauch-Tung-Striebel smoother\n"
            "over the same model. Writes estimate.csv (velocity and friction per sample),\n"
            "summary.json, observer.toml and plots of friction against velocity, against\n"
            "displacement around reversals (pre-sliding) and over time."
        ),
        examples=[
            "nanostage estimate log.csv --mass 10 --position-unit nm --out est",
            "nanostage estimate DATA_EMPS.mat --mass 95.1 --time-column t --position-column qm "
            "--force-column vir --force-scale gtau",
        ],
    )
    add_log_arguments(p)
    p.add_argument("--mass", type=mass_kg, required=True, help="moving mass (kg)")
    p.add_argument(
        "--force-constant",
        type=force_constant_n_per_a,
        default=None,
        help="motor force constant (N/A) (default: none; needed with --current-column)",
    )
    p.add_argument(
        "--observer-config",
        type=existing_file,
        default=None,
        help="observer.toml (default: tuning derived from the log)",
    )
    add_out(p, "estimate-output", "estimate.csv, summary.json, observer.toml and the plots")
    p.set_defaults(func=_cmd_estimate)
