"""``nanostage tune``: search the observer's Q and adaptive-R law, write observer.toml."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import Progress, UsageError, existing_file, load_stages, number, out_dir
from ._sweep import add_scheduler_option, scheduler_executor


def _trajectories(text: str) -> tuple[str, ...]:
    from ..studies.tune import TRAJECTORY_SETS

    items = tuple(t.strip() for t in text.split(",") if t.strip())
    bad = [t for t in items if t not in TRAJECTORY_SETS]
    if not items or bad:
        raise argparse.ArgumentTypeError(
            f"must be a comma-separated subset of {','.join(TRAJECTORY_SETS)}, got {text!r}"
        )
    return items


def _cmd_tune(args: argparse.Namespace) -> int:
    from ..studies.tune import tune

    stage, plant = load_stages(args)
    if args.budget < 2 and "linear" in args.trajectories:
        raise UsageError("--budget must be >= 2")
    bar = Progress(args.budget, "tune")
    with scheduler_executor(args.scheduler) as executor:
        result = tune(
            stage,
            plant=plant,
            trajectories=args.trajectories,
            budget=args.budget,
            seed=args.seed,
            bandwidth_hz=args.bandwidth_hz,
            executor=executor,
            progress=lambda e: bar.step(f"geo-mean NRMSE {e.mean_nrmse_percent:.4g} %"),
            out=args.out,
        )
    print(f"{'parameter':<22} {'unit':<8} {'paper (start)':>14} {'tuned':>14}")
    for row in result.comparison():
        start = "-" if row["start"] is None else f"{row['start']:.4g}"
        tuned = "-" if row["tuned"] is None else f"{row['tuned']:.4g}"
        print(f"{row['parameter']:<22} {row['unit']:<8} {start:>14} {tuned:>14}")
    print(
        f"wrote {args.out}/observer.toml, tune.json, convergence.png "
        f"({len(result.history)} evaluations, {result.extra['skipped_unstable']} unstable "
        f"skipped, {result.wall_time_s:.1f} s)"
    )
    return 0


def add_parser(sub) -> None:
    """Register ``nanostage tune`` on the subparsers ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommand registry of the main parser.
    """
    from ..studies import DEFAULT_BANDWIDTH_HZ

    tune = sub.add_parser("tune", help="tune the observer's Q and adaptive-R law (Nelder-Mead)")
    tune.add_argument(
        "--stage",
        type=existing_file,
        help="nominal stage TOML, the controllers' design model (default: Stage.default())",
    )
    tune.add_argument(
        "--plant", type=existing_file, help="stage TOML of the simulated plant (default: --stage)"
    )
    tune.add_argument(
        "--trajectories",
        type=_trajectories,
        default=("sine-grid", "linear"),
        help="comma-separated: sine-grid, linear (default: both)",
    )
    tune.add_argument(
        "--budget",
        type=number(1, 10_000, integer=True),
        default=40,
        help="candidate evaluations (default 40)",
    )
    tune.add_argument("--seed", type=number(0, 2**32 - 1, integer=True), default=0)
    tune.add_argument(
        "--bandwidth-hz",
        type=number(0, 625, low_open=True),
        default=DEFAULT_BANDWIDTH_HZ,
        help="PID crossover (Hz)",
    )
    add_scheduler_option(tune)
    tune.add_argument("--out", type=out_dir, default=Path("tuning"))
    tune.set_defaults(func=_cmd_tune)
