"""``nanostage simulate``: one closed-loop run, PID with or without the observer.

The run streams (:func:`nanostage.sim.simulate_to`): the loop runs in chunks, the trace is
written chunk by chunk (every period, or decimated by ``--trace-rate``, or not at all with
``--no-trace``), metrics and verdicts are kept in one pass, the plot is drawn from a
min/max envelope, so any legal run stays within about 500 MB
(``benchmarks/bench_memory.py``).
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from ._common import (
    NM,
    UsageError,
    add_command,
    add_out,
    add_preset_option,
    add_seed,
    existing_file,
    load_stages,
    number,
    pid_design,
)

#: shortest amplitude or distance (nm): below it a reference's variance underflows the
#: NRMSE (paper eq. 8) and no interferometer resolves it
MIN_LENGTH_NM = 1e-3
#: smallest velocity, acceleration and jerk limit (nm/s^k): the trajectory's physical
#: floor of 1e-12 in SI (below it the double-S arithmetic underflows)
MIN_LIMIT_NM = 1e-3
#: longest simulated run (s): an hour of the loop, about 2 minutes of computing
MAX_DURATION_S = 3600.0
#: most samples of the reference trajectory itself (it is sampled at the control rate up
#: to this, more coarsely beyond: the loop evaluates its exact closed form anyway)
REFERENCE_SAMPLES = 1_000_000


def _reference_rate(duration: float, rate: float) -> float:
    """The control rate, or an integer fraction of it keeping the reference small."""
    return rate / max(1, math.ceil(duration * rate / REFERENCE_SAMPLES))


def _reference(args: argparse.Namespace, rate: float):
    from ..trajectory import move_duration, point_to_point, sine
    from ..trajectory._trajectory import grid_count

    if args.trajectory == "sine":
        duration = args.duration_s if args.duration_s is not None else 2.0 / args.frequency_hz
        if duration > MAX_DURATION_S:
            raise UsageError(
                f"--frequency-hz {args.frequency_hz:g} gives a default --duration-s of two "
                f"periods, {duration:g} s, above the limit of {MAX_DURATION_S:g} s: raise "
                "--frequency-hz or give --duration-s"
            )
        n = round(duration * rate)
        if n < 2:
            raise UsageError("--duration-s is shorter than two control periods")
        ref = sine(
            args.amplitude_nm * NM, args.frequency_hz, duration, _reference_rate(duration, rate)
        )
        # from the second period on: the start-up transient is left out
        period = 1.0 / args.frequency_hz
        start = period if n / rate >= 2 * period else 0.0
        label = f"sine {args.amplitude_nm:g} nm, {args.frequency_hz:g} Hz"
        meta = {
            "trajectory": "sine",
            "amplitude_nm": args.amplitude_nm,
            "frequency_hz": args.frequency_hz,
        }
        # the control instants of the sine sampled at the control rate: k < n
        return ref, (n - 1) / rate, start, meta, label
    if abs(args.distance_nm) < MIN_LENGTH_NM:
        raise UsageError(
            f"--distance-nm must be at least {MIN_LENGTH_NM:g} nm in magnitude, "
            f"got {args.distance_nm:g}"
        )
    move = (
        args.distance_nm * NM,
        args.max_velocity_nm_s * NM,
        args.max_acceleration_nm_s2 * NM,
        args.max_jerk_nm_s3 * NM,
    )
    rests = {"dwell": args.dwell_s, "return_trip": not args.no_return}
    duration = move_duration(*move, **rests, origin_dwell=args.dwell_s)
    if duration > MAX_DURATION_S:
        raise UsageError(
            f"--trajectory linear lasts {duration:.6g} s (--distance-nm {args.distance_nm:g} "
            f"at --max-velocity-nm-s {args.max_velocity_nm_s:g}, --max-acceleration-nm-s2 "
            f"{args.max_acceleration_nm_s2:g}, --max-jerk-nm-s3 {args.max_jerk_nm_s3:g}, "
            f"--dwell-s {args.dwell_s:g}), above the limit of {MAX_DURATION_S:g} s"
        )
    if args.duration_s is not None and args.duration_s < duration:
        raise UsageError(
            f"--duration-s must be >= the move's duration ({duration:.3f} s) for "
            f"--trajectory linear, got {args.duration_s:g}"
        )
    ref = point_to_point(*move, _reference_rate(duration, rate), **rests, origin_dwell=args.dwell_s)
    label = f"linear {args.distance_nm:g} nm" + ("" if args.no_return else " with return")
    meta = {
        "trajectory": "linear",
        "distance_nm": args.distance_nm,
        "max_velocity_nm_s": args.max_velocity_nm_s,
        "max_acceleration_nm_s2": args.max_acceleration_nm_s2,
        "max_jerk_nm_s3": args.max_jerk_nm_s3,
        "dwell_s": args.dwell_s,
        "return_trip": not args.no_return,
    }
    # the control instants of the move sampled at the control rate: up to its first
    # sample at or after the end of the move
    return ref, (grid_count(duration, rate) - 1) / rate, 0.0, meta, label


def _tracking_figure(envelope, metric_start: float, nrmse_percent, head: str):
    """The tracking plot of the run, its name above the NRMSE title (drawn by the figure
    process: the arguments are the streamed run's envelope and figures, picklable)."""
    from ..sim.plot import draw_tracking

    fig = draw_tracking(envelope, "", metric_start=metric_start, nrmse_percent=nrmse_percent)
    ax = fig.axes[0]
    ax.set_title(f"{head}\n{ax.get_title()}".strip(), fontsize=10)
    return fig


def _cmd_simulate(args: argparse.Namespace) -> int:
    # numba is imported before the fork (with nanostage.sim, which the figure's module
    # belongs to): imported again by the figure process too, it cost a core 0.4 s
    import nanostage.sim.plot  # noqa: F401

    from ._figures import figure_process

    # the figure process imports matplotlib while this one imports SciPy, designs the
    # controller, loads the cached kernels (numba's set-up) and runs the loop
    with figure_process() as figures:
        return _simulate(args, figures)


def _simulate(args: argparse.Namespace, figures) -> int:
    from .._version import __version__
    from ..control import PID
    from ..io import atomic_write_text, staged_directory
    from ..sim import simulate_to

    # the controller is designed on the nominal stage; the plant is what is simulated
    stage, plant = load_stages(args)
    if args.trace_rate is not None and args.trace_rate > stage.control_rate:
        raise UsageError(
            f"--trace-rate must be in (0, {stage.control_rate:g}] Hz (the control rate), "
            f"got {args.trace_rate:g}"
        )
    ref, end, start, traj_meta, label = _reference(args, stage.control_rate)
    bandwidth_hz, pid_options = pid_design(args)
    pid = PID.for_stage(stage, bandwidth_hz, **pid_options)
    observer = None
    if args.observer != "none":
        from ._reproduce import load_compensator

        observer = load_compensator(args.observer, args.observer_config, stage)
    trace_name = None if args.no_trace else f"trace.{args.trace_format}"
    # the plot's own title is the NRMSE over the metric window: the run's name above it
    head = f"{label}, PID" + ("" if observer is None else f" + observer ({args.observer})")
    drawing = []

    def draw(run) -> None:
        # the loop has ended: the figure is drawn while the trace's last rows are written
        v = run.verdicts
        drawing.append(
            figures.render(_tracking_figure, run.envelope, v.start, v.nrmse_percent, head)
        )

    with staged_directory(args.out) as out:
        run = simulate_to(
            None if trace_name is None else out / trace_name,
            plant,
            ref,
            pid,
            observer,
            seed=args.seed,
            duration=end,
            trace_rate=args.trace_rate,
            metric_start=start,
            on_end=draw,
        )
        summary: dict[str, Any] = {
            **run.summary(),
            "observer": args.observer,
            **traj_meta,
            "seed": args.seed,
            "bandwidth_hz": bandwidth_hz,
            "preset": args.preset,
            "pid_options": pid_options,
            "controller": {
                "kp": pid.kp,
                "ki": pid.ki,
                "kd": pid.kd,
                "derivative_cutoff_hz": pid.derivative_cutoff_hz,
                "nonlinear_gain": pid.nonlinear_gain,
                "nonlinear_width": pid.nonlinear_width,
            },
            "stage": stage.to_dict(),
            "plant": plant.to_dict(),
            "nanostage_version": __version__,
        }
        summary.pop("trace_rate_hz", None)
        summary["trace"] = trace_name
        summary["trace_rate_hz"] = None if trace_name is None else run.trace_rate
        atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
        figures.write(drawing[0], out / "tracking.png", f"{args.out}/tracking.png")
    nrmse = summary["nrmse_percent"]
    nrmse_text = "n/a" if nrmse is None else f"{nrmse:.3g} %"
    cycle = "no"
    if run.limit_cycle:
        cycle = f"yes ({run.verdicts.limit_cycle_hz:.3g} Hz)"
    tracking = {True: "yes", False: "NO", None: "n/a"}[run.tracking]
    print(
        f"{label}, observer {args.observer}: NRMSE {nrmse_text} (from t = {start:g} s), "
        f"rms {summary['rms_error_nm']:.3g} nm, peak {summary['peak_error_nm']:.3g} nm, "
        f"stable {'yes' if run.stable else 'NO'}{' (' + run.reason + ')' if run.reason else ''}, "
        f"limit cycle {cycle}, tracking {tracking}"
    )
    files = ["summary.json"] + ([] if trace_name is None else [trace_name]) + ["tracking.png"]
    print(f"wrote {args.out}/" + ", ".join(files))
    return 0


def add_parser(sub) -> None:
    """Register ``nanostage simulate`` on the subparsers ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommand registry of the main parser.
    """
    # light: neither the compensators nor numba nor SciPy load to build the parser
    from ..studies.controllers import COMPENSATOR_KINDS, DEFAULT_BANDWIDTH_HZ

    sim = add_command(
        sub,
        "simulate",
        help="closed-loop run: PID with or without the observer",
        description=(
            "One closed-loop run of the stage: a sine or a jerk-limited linear move, tracked by\n"
            "a PID with or without the Kalman friction observer fed forward. Writes\n"
            "summary.json (NRMSE, rms and peak error, verdicts), trace.csv (every signal)\n"
            "and tracking.png. Lengths in nm, times in s."
        ),
        examples=[
            "nanostage simulate                    # 2000 nm / 0.5 Hz sine, PID + observer",
            "nanostage simulate --observer none --amplitude-nm 5000 --frequency-hz 1",
            "nanostage simulate --trajectory linear --observer kalman-adaptive --out move",
        ],
    )
    sim.add_argument(
        "--stage",
        type=existing_file,
        help="nominal stage TOML the controller is designed on (default: the built-in "
        "stage, Stage.default())",
    )
    sim.add_argument(
        "--plant",
        type=existing_file,
        help="stage TOML of the simulated plant (default: the --stage one)",
    )
    add_preset_option(sim)
    sim.add_argument(
        "--trajectory",
        choices=["sine", "linear"],
        default="sine",
        help="reference: a sine, or the jerk-limited linear move (the paper's Fig. 3)",
    )
    sim.add_argument(
        "--amplitude-nm",
        type=number(MIN_LENGTH_NM, 1e8),
        default=2000.0,
        help="sine amplitude (nm)",
    )
    sim.add_argument(
        "--frequency-hz",
        type=number(0, 100, low_open=True),
        default=0.5,
        help="sine frequency (Hz), in (0, 100]",
    )
    sim.add_argument(
        "--distance-nm",
        type=number(-1e9, 1e9),
        default=1e7,
        help=f"linear move distance (nm), at least {MIN_LENGTH_NM:g} nm in magnitude",
    )
    sim.add_argument(
        "--max-velocity-nm-s",
        type=number(MIN_LIMIT_NM, 1e9),
        default=4e5,
        help="linear move: velocity limit (nm/s)",
    )
    sim.add_argument(
        "--max-acceleration-nm-s2",
        type=number(MIN_LIMIT_NM, 1e10),
        default=2e6,
        help="linear move: acceleration limit (nm/s^2)",
    )
    sim.add_argument(
        "--max-jerk-nm-s3",
        type=number(MIN_LIMIT_NM, 1e12),
        default=3e5,
        help="linear move: jerk limit (nm/s^3)",
    )
    sim.add_argument(
        "--dwell-s",
        type=number(0, 600),
        default=1.0,
        help="rest before, between and after the legs of the linear move (s)",
    )
    sim.add_argument("--no-return", action="store_true", help="linear move without return")
    sim.add_argument(
        "--compensator",
        "--observer",
        dest="observer",
        choices=COMPENSATOR_KINDS,
        default="kalman",
        help="friction compensator fed forward beside the PID, designed on the nominal "
        "stage; every kind but the feedforwards takes --observer-config; --observer is the same "
        "option",
    )
    sim.add_argument(
        "--observer-config",
        type=existing_file,
        default=None,
        help="observer.toml or compensator.toml (from `nanostage tune [--compensator "
        "KIND]`), for the same --compensator (default: the paper's Q and R, the kind's "
        "default design)",
    )
    sim.add_argument(
        "--bandwidth-hz",
        type=number(0, 1e9, low_open=True),
        default=None,
        help=f"PID crossover for PID.for_stage (Hz; default {DEFAULT_BANDWIDTH_HZ:g}, or the "
        "--preset's), within the stage's reachable range "
        "(PID.min_bandwidth_hz to PID.max_bandwidth_hz: up to 535.8 Hz on the default stage)",
    )
    sim.add_argument(
        "--duration-s",
        type=number(0, MAX_DURATION_S, low_open=True),
        default=None,
        help=f"simulated time (s), at most {MAX_DURATION_S:g}; a linear move must fit in it "
        "(default: two periods of the sine, or the whole move)",
    )
    add_seed(sim)
    sim.add_argument(
        "--trace-format",
        choices=["csv", "parquet"],
        default="csv",
        help="file format of the trace (parquet needs pandas and pyarrow)",
    )
    sim.add_argument(
        "--trace-rate",
        type=number(0, 1e9, low_open=True),
        default=None,
        help="write every q-th control period to the trace, q = floor(control rate / HZ) "
        "(default: every period); the metrics use every period",
    )
    sim.add_argument("--no-trace", action="store_true", help="write no trace file")
    add_out(sim, "nanostage-output", "summary.json, the trace and tracking.png")
    sim.set_defaults(func=_cmd_simulate)
