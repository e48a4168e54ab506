"""``nanostage simulate``: one closed-loop run, PID with or without the observer."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ._common import NM, UsageError, existing_file, number, out_dir

#: shortest amplitude or distance (nm): below it a reference's variance underflows the
#: NRMSE (paper eq. 8) and no interferometer resolves it
MIN_LENGTH_NM = 1e-3


def _reference(args: argparse.Namespace, rate: float):
    from ..trajectory import point_to_point, sine

    if args.trajectory == "sine":
        duration = args.duration_s if args.duration_s is not None else 2.0 / args.frequency_hz
        if duration * rate < 2:
            raise UsageError("--duration-s is shorter than two control periods")
        ref = sine(args.amplitude_nm * NM, args.frequency_hz, duration, rate)
        # from the second period on: the start-up transient is left out
        period = 1.0 / args.frequency_hz
        start = period if ref.duration >= 2 * period else 0.0
        label = f"sine {args.amplitude_nm:g} nm, {args.frequency_hz:g} Hz"
        return (
            ref,
            start,
            {
                "trajectory": "sine",
                "amplitude_nm": args.amplitude_nm,
                "frequency_hz": args.frequency_hz,
            },
            label,
        )
    if abs(args.distance_nm) < MIN_LENGTH_NM:
        raise UsageError(
            f"--distance-nm must be at least {MIN_LENGTH_NM:g} nm in magnitude, "
            f"got {args.distance_nm:g}"
        )
    ref = point_to_point(
        args.distance_nm * NM,
        args.max_velocity_nm_s * NM,
        args.max_acceleration_nm_s2 * NM,
        args.max_jerk_nm_s3 * NM,
        rate,
        dwell=args.dwell_s,
        return_trip=not args.no_return,
        origin_dwell=args.dwell_s,
    )
    if args.duration_s is not None and args.duration_s < ref.duration:
        raise UsageError(
            f"--duration-s must be >= the move's duration ({ref.duration:.3f} s) for "
            f"--trajectory linear, got {args.duration_s:g}"
        )
    label = f"linear {args.distance_nm:g} nm" + ("" if args.no_return else " with return")
    return (
        ref,
        0.0,
        {
            "trajectory": "linear",
            "distance_nm": args.distance_nm,
            "max_velocity_nm_s": args.max_velocity_nm_s,
            "max_acceleration_nm_s2": args.max_acceleration_nm_s2,
            "max_jerk_nm_s3": args.max_jerk_nm_s3,
            "dwell_s": args.dwell_s,
            "return_trip": not args.no_return,
        },
        label,
    )


def _cmd_simulate(args: argparse.Namespace) -> int:
    import matplotlib.pyplot as plt

    from .._version import __version__
    from ..control import PID
    from ..io import atomic_write_text, staged_directory
    from ..sim import simulate
    from ..stage import Stage

    # the controller is designed on the nominal stage; the plant is what is simulated
    stage = Stage.from_toml(args.stage) if args.stage else Stage.default()
    plant = Stage.from_toml(args.plant) if args.plant else stage
    if plant.control_rate != stage.control_rate:
        raise UsageError(
            f"--plant control_rate must equal the --stage one ({stage.control_rate:g} Hz: "
            f"the controller runs at its own rate), got {plant.control_rate:g} Hz"
        )
    ref, start, traj_meta, label = _reference(args, stage.control_rate)
    pid = PID.for_stage(stage, args.bandwidth_hz)
    observer = None
    if args.observer != "none":
        from ._reproduce import load_configs

        constant, adaptive = load_configs(args.observer_config)
        cfg = adaptive if args.observer == "kalman-adaptive" else constant
        observer = cfg.build(stage.mass, stage.force_constant, stage.control_period)
    result = simulate(plant, ref, pid, observer, seed=args.seed)
    summary: dict[str, Any] = {
        **result.summary(start),
        "observer": args.observer,
        **traj_meta,
        "seed": args.seed,
        "bandwidth_hz": args.bandwidth_hz,
        "controller": {
            "kp": pid.kp,
            "ki": pid.ki,
            "kd": pid.kd,
            "derivative_cutoff_hz": pid.derivative_cutoff_hz,
        },
        "stage": stage.to_dict(),
        "plant": plant.to_dict(),
        "nanostage_version": __version__,
    }
    fig = result.plot()
    fig.axes[0].set_title(f"{label}, PID" + ("" if observer is None else f" + {args.observer}"))
    with staged_directory(args.out) as out:
        if args.trace_format == "parquet":
            result.to_frame().to_parquet(out / "trace.parquet")
        else:
            result.write_csv(out / "trace.csv")
        atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
        fig.savefig(out / "tracking.png", dpi=110)
    plt.close(fig)
    nrmse = summary["nrmse_percent"]
    nrmse_text = "n/a" if nrmse is None else f"{nrmse:.3g} %"
    print(
        f"{label}, observer {args.observer}: NRMSE {nrmse_text} (from t = {start:g} s), "
        f"rms {summary['rms_error_nm']:.2f} nm, peak {summary['peak_error_nm']:.2f} nm, "
        f"stable {result.stable}{' (' + result.reason + ')' if result.reason else ''}"
    )
    print(f"wrote {args.out}/summary.json, trace.{args.trace_format}, tracking.png")
    return 0


def add_parser(sub) -> None:
    """Register ``nanostage simulate`` on the subparsers ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommand registry of the main parser.
    """
    from ..studies import DEFAULT_BANDWIDTH_HZ

    sim = sub.add_parser("simulate", help="closed-loop run: PID with or without the observer")
    sim.add_argument(
        "--stage",
        type=existing_file,
        help="nominal stage TOML the controller is designed on (default: Stage.default())",
    )
    sim.add_argument(
        "--plant",
        type=existing_file,
        help="stage TOML of the simulated plant (default: the --stage one)",
    )
    sim.add_argument("--trajectory", choices=["sine", "linear"], default="sine")
    sim.add_argument("--amplitude-nm", type=number(MIN_LENGTH_NM, 1e8), default=2000.0)
    sim.add_argument("--frequency-hz", type=number(0, 100, low_open=True), default=0.5)
    sim.add_argument(
        "--distance-nm",
        type=number(-1e9, 1e9),
        default=1e7,
        help=f"linear move distance (nm), at least {MIN_LENGTH_NM:g} nm in magnitude",
    )
    sim.add_argument("--max-velocity-nm-s", type=number(0, 1e9, low_open=True), default=4e5)
    sim.add_argument("--max-acceleration-nm-s2", type=number(0, 1e10, low_open=True), default=2e6)
    sim.add_argument("--max-jerk-nm-s3", type=number(0, 1e12, low_open=True), default=3e5)
    sim.add_argument(
        "--dwell-s",
        type=number(0, 600),
        default=1.0,
        help="rest before, between and after the legs of the linear move (s)",
    )
    sim.add_argument("--no-return", action="store_true", help="linear move without return")
    sim.add_argument("--observer", choices=["none", "kalman", "kalman-adaptive"], default="kalman")
    sim.add_argument(
        "--observer-config",
        type=existing_file,
        default=None,
        help="observer.toml (from `nanostage tune`); default: the paper's Q and R",
    )
    sim.add_argument(
        "--bandwidth-hz",
        type=number(0, 625, low_open=True),
        default=DEFAULT_BANDWIDTH_HZ,
        help="PID crossover for PID.for_stage (Hz)",
    )
    sim.add_argument("--duration-s", type=number(0, 3600, low_open=True), default=None)
    sim.add_argument("--seed", type=number(0, 2**32 - 1, integer=True), default=0)
    sim.add_argument("--trace-format", choices=["csv", "parquet"], default="csv")
    sim.add_argument("--out", type=out_dir, default=Path("nanostage-output"))
    sim.set_defaults(func=_cmd_simulate)
