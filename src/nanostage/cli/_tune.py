"""``nanostage tune``: search the observer's Q and adaptive-R law (or any tunable
compensator kind's design), write observer.toml (or compensator.toml)."""

from __future__ import annotations

import argparse

from ._common import (
    Progress,
    UsageError,
    add_command,
    add_out,
    add_seed,
    existing_file,
    load_stages,
    number,
)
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


def _tunable(text: str) -> str:
    from ..compensators.space import tunable_kinds

    if text not in tunable_kinds():
        why = " has nothing to tune" if text in _kinds() else " is not a compensator kind"
        raise argparse.ArgumentTypeError(
            f"{text!r}{why}; tunable kinds: {', '.join(tunable_kinds())}"
        )
    return text


def _kinds() -> tuple[str, ...]:
    from ..studies.controllers import compensator_kinds

    return compensator_kinds()


def _cmd_tune(args: argparse.Namespace) -> int:
    from ..studies.tune import tune

    stage, plant = load_stages(args)
    if args.budget < 2 and "linear" in args.trajectories:
        raise UsageError("--budget must be >= 2")
    bar = Progress(args.budget, "tune")
    with scheduler_executor(args.scheduler) as executor:
        result = tune(
            stage,
            compensator=args.compensator,
            plant=plant,
            trajectories=args.trajectories,
            budget=args.budget,
            seed=args.seed,
            bandwidth_hz=args.bandwidth_hz,
            executor=executor,
            progress=lambda e: bar.step(f"geo-mean NRMSE {e.mean_nrmse_percent:.4g} %"),
            out=args.out,
        )
    head = "paper (start)" if args.compensator == "kalman" else "default (start)"
    print(f"{'parameter':<22} {'unit':<8} {head:>16} {'tuned':>14}")
    for row in result.comparison():
        start = "-" if row["start"] is None else f"{row['start']:.4g}"
        tuned = "-" if row["tuned"] is None else f"{row['tuned']:.4g}"
        print(f"{row['parameter']:<22} {row['unit']:<8} {start:>16} {tuned:>14}")
    print(
        f"wrote {args.out}/{result.file_name}, tune.json, convergence.png "
        f"({len(result.history)} evaluations, {result.extra['skipped_unstable']} skipped: "
        f"unstable, or {result.extra['rejected_by_analysis']} rejected by the loop analysis; "
        f"{result.wall_time_s:.1f} s)"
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

    tune = add_command(
        sub,
        "tune",
        help="tune a compensator's design: the observer's Q and R law, a DOB's or an ESO's "
        "bandwidth (Nelder-Mead)",
        description=(
            "Searches the compensator's design parameters with scipy's Nelder-Mead from its\n"
            "default design, minimising the geometric-mean NRMSE over the chosen trajectories;\n"
            "candidates outside the loop-margin bounds (peak |S| <= 2, disk margin >= 0.5 on\n"
            "the nominal stage) are rejected unsimulated. The default, kalman, tunes the\n"
            "paper's observer pair (process noise Q; the velocity-scaled R law with the\n"
            "linear move). Writes observer.toml (Kalman kinds) or compensator.toml (dob,\n"
            "eso, feedforward+kalman), read back by --observer-config with the same\n"
            "--compensator; tune.json and convergence.png."
        ),
        examples=[
            "nanostage tune --budget 40 --out tuning",
            "nanostage reproduce --observer-config tuning/observer.toml   # use the result",
            "nanostage tune --compensator eso --budget 20 --out eso-tuning",
            "nanostage simulate --compensator eso --observer-config eso-tuning/compensator.toml",
        ],
    )
    tune.add_argument(
        "--stage",
        type=existing_file,
        help="nominal stage TOML, the controllers' design model (default: Stage.default())",
    )
    tune.add_argument(
        "--plant", type=existing_file, help="stage TOML of the simulated plant (default: --stage)"
    )
    tune.add_argument(
        "--compensator",
        "--observer",
        dest="compensator",
        type=_tunable,
        default="kalman",
        metavar="KIND",
        help="compensator kind whose design is tuned: kalman (the paper's observer pair: "
        "constant R on the sines, velocity-scaled R on the move), kalman-adaptive, "
        "kalman-reference, kalman-mehra, kalman-sage-husa (Q and the R law's parameters), "
        "dob (bandwidth in Hz, Q-filter order), eso (bandwidth in Hz), feedforward+kalman "
        "(the residual observer's Q); --observer is the same option (default: kalman)",
    )
    tune.add_argument(
        "--trajectories",
        type=_trajectories,
        default=("sine-grid", "linear"),
        help="trajectories scored, comma-separated: sine-grid (the 12 sines), linear (the "
        "10 mm move) (default: both)",
    )
    tune.add_argument(
        "--budget",
        type=number(1, 10_000, integer=True),
        default=40,
        help="candidate evaluations (scipy's maxfev), 1 to 10000; a kind other than kalman "
        "does not simulate a point clipped to its box twice (default 40)",
    )
    add_seed(tune)
    tune.add_argument(
        "--bandwidth-hz",
        type=number(0, 625, low_open=True),
        default=DEFAULT_BANDWIDTH_HZ,
        help="PID crossover (Hz), within the stage's reachable range",
    )
    add_scheduler_option(tune)
    add_out(tune, "tuning", "observer.toml or compensator.toml, tune.json and convergence.png")
    tune.set_defaults(func=_cmd_tune)
