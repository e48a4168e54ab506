"""``nanostage reproduce``: the founding paper's whole study, with figures and a report."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ._common import Progress, existing_file, load_stages, number, out_dir
from ._sweep import add_scheduler_option, scheduler_executor


def load_configs(path: Path | None):
    """The constant-R and adaptive-R observer tunings for ``--observer-config``.

    Parameters
    ----------
    path : pathlib.Path or None
        An ``observer.toml``; the paper's tuning if None.

    Returns
    -------
    tuple of ObserverConfig
        ``(constant, adaptive)``: the file's Q and R with a constant R, and with the file's
        velocity-scaled law (the paper's law if the file has none).
    """
    from ..compensators import ConstantR, ObserverConfig, VelocityScaledR

    if path is None:
        return ObserverConfig.paper(), ObserverConfig.paper(adaptive=True)
    cfg = ObserverConfig.from_toml(path)
    law = cfg.r_schedule
    if not isinstance(law, VelocityScaledR):
        law = ObserverConfig.paper(adaptive=True).r_schedule
    return ObserverConfig(cfg.Q, cfg.R, ConstantR()), ObserverConfig(cfg.Q, cfg.R, law)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from ..studies import progress_steps, reproduce

    stage, plant = load_stages(args)
    constant, adaptive = load_configs(args.observer_config)
    bar = Progress(progress_steps(), "reproduce")
    with scheduler_executor(args.scheduler) as executor:
        done = reproduce(
            stage,
            plant=plant,
            config=constant,
            adaptive=adaptive,
            bandwidth_hz=args.bandwidth_hz,
            seed=args.seed,
            workers=args.workers,
            executor=executor,
            progress=bar.step,
            out=args.out,
        )
    rep = done["paper"]
    _print_table(rep, done.summary)
    figures = sum(len(section.figures) for section in done.sections)
    print(
        f"wrote {args.out}/report.html, summary.json, sine_nrmse.csv, linear.csv and "
        f"{figures} figures ({rep.wall_time_s:.1f} s of simulation)"
    )
    return 0


def _print_table(rep, summary: dict[str, Any]) -> None:
    print(f"{'f (Hz)':>6} {'a (nm)':>7} {'PID %':>9} {'PID+KF %':>9} {'ratio':>6}")
    for f, a, pid, kf in rep.sine_pairs():
        print(f"{f:6g} {a * 1e9:7g} {pid:9.4f} {kf:9.4f} {pid / kf:6.1f}")
    print(
        "linear move:",
        ", ".join(f"{r['controller']} {r['nrmse_percent']:.3g} %" for r in rep.linear_rows()),
    )
    print(
        f"paper: 8.42 % -> 0.56 % at 0.5 Hz / 2000 nm; here "
        f"{summary['sine_0p5hz_2000nm_nrmse_percent']['pid']:.3f} % -> "
        f"{summary['sine_0p5hz_2000nm_nrmse_percent']['pid+kf']:.4f} % "
        f"({summary['sine_0p5hz_2000nm_ratio']:.1f}x)"
    )


def add_parser(sub) -> None:
    """Register ``nanostage reproduce`` on the subparsers ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommand registry of the main parser.
    """
    from ..studies import DEFAULT_BANDWIDTH_HZ

    rep = sub.add_parser("reproduce", help="the founding paper's study: tables, figures, report")
    rep.add_argument(
        "--stage",
        type=existing_file,
        help="nominal stage TOML, the controllers' design model (default: Stage.default())",
    )
    rep.add_argument(
        "--plant", type=existing_file, help="stage TOML of the simulated plant (default: --stage)"
    )
    rep.add_argument(
        "--observer-config",
        type=existing_file,
        default=None,
        help="observer.toml (from `nanostage tune`); default: the paper's Q, R",
    )
    rep.add_argument(
        "--bandwidth-hz",
        type=number(0, 625, low_open=True),
        default=DEFAULT_BANDWIDTH_HZ,
        help="PID crossover (Hz)",
    )
    rep.add_argument("--seed", type=number(0, 2**32 - 1, integer=True), default=0)
    rep.add_argument(
        "--workers",
        type=number(1, 64, integer=True),
        default=None,
        help="processes (default: the CPU count); ignored with --scheduler",
    )
    add_scheduler_option(rep)
    rep.add_argument("--out", type=out_dir, default=Path("reproduction"))
    rep.set_defaults(func=_cmd_reproduce)
