"""``nanostage estimate``: velocity and friction over a measured log (observer + smoother).

Also the log options shared with ``nanostage identify`` (:func:`add_log_arguments`,
:func:`load_log_from_args`).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from ._common import UsageError, existing_file, number, out_dir

FORMATS = ("auto", "csv", "mat", "parquet")


def _scale(text: str) -> float | str:
    """``--force-scale``: a non-zero finite number, or the name of a scalar of a .mat file."""
    try:
        value = float(text)
    except ValueError:
        if text.isidentifier():
            return text
        raise argparse.ArgumentTypeError(
            f"expected a number or a .mat scalar variable name, got {text!r}"
        ) from None
    if not math.isfinite(value) or value == 0.0:
        raise argparse.ArgumentTypeError(f"must be a finite non-zero number, got {text!r}")
    return value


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
    g.add_argument("--reference-column", help="reference position column (optional)")
    g.add_argument("--time-unit", choices=list(TIME_UNITS), default="s")
    g.add_argument("--position-unit", choices=list(POSITION_UNITS), default="m")
    g.add_argument("--force-unit", choices=list(FORCE_UNITS), default="N")
    g.add_argument("--current-unit", choices=list(CURRENT_UNITS), default="A")
    g.add_argument(
        "--force-scale",
        type=_scale,
        default=1.0,
        help="gain applied to the force column, e.g. a drive gain in N/V (EMPS: 35.15), or "
        "the name of a scalar variable of a .mat file holding it (EMPS: gtau)",
    )
    g.add_argument(
        "--time-tolerance",
        type=number(0, 1, low_open=True),
        default=0.01,
        help="allowed deviation of a sample step from the mean, as a fraction (default 0.01)",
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
        force_scale=args.force_scale,
        file_format=None if args.format == "auto" else args.format,
        time_tolerance=args.time_tolerance,
    )


def observer_config_from_args(args: argparse.Namespace):
    """The ``--observer-config`` file as an :class:`ObserverConfig`, or None."""
    from ..compensators.config import ObserverConfig

    if args.observer_config is None:
        return None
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
    import matplotlib.pyplot as plt

    from .._version import __version__
    from ..identify.estimate import estimate
    from ..identify.figures import plot_friction_time, plot_presliding, plot_stribeck
    from ..io import atomic_write_text, staged_directory

    log = load_log_from_args(args)
    k = force_constant_for(log, args.force_constant)
    config = observer_config_from_args(args)
    est = estimate(log, args.mass, k, config)
    figures = {
        "friction_time.png": plot_friction_time(est),
        "stribeck.png": plot_stribeck(est),
        "presliding.png": plot_presliding(est),
    }
    summary = {"nanostage_version": __version__, **est.summary()}
    with staged_directory(args.out) as out:
        est.write_csv(out / "estimate.csv")
        atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
        est.config.to_toml(out / "observer.toml")
        for name, fig in figures.items():
            fig.savefig(out / name, dpi=110)
    for fig in figures.values():
        plt.close(fig)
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
    p = sub.add_parser(
        "estimate",
        help="velocity and friction over a measured log: Kalman observer and RTS smoother",
    )
    add_log_arguments(p)
    p.add_argument(
        "--mass", type=number(0, 1e6, low_open=True), required=True, help="moving mass (kg)"
    )
    p.add_argument(
        "--force-constant",
        type=number(0, 1e6, low_open=True),
        default=None,
        help="motor force constant (N/A), for a current log",
    )
    p.add_argument(
        "--observer-config",
        type=existing_file,
        default=None,
        help="observer.toml (default: tuning derived from the log)",
    )
    p.add_argument("--out", type=out_dir, default=Path("estimate-output"))
    p.set_defaults(func=_cmd_estimate)
