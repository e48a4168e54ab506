"""``nanostage analyze``: margins and sensitivities of the sampled loop (nanostage.analysis).

Writes ``analysis.json`` (per loop ``crossover_hz, gain_margin_db, phase_margin_deg,
disk_margin, peak_sensitivity, peak_complementary`` and more) and the figures (Bode of L,
|S| and |T|, Nyquist, |PS|), the folder whole or not at all.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from ._common import (
    add_command,
    add_out,
    add_preset_option,
    existing_file,
    load_stages,
    number,
    pid_design,
)


def _speeds(text: str) -> tuple[float, ...]:
    items = [t.strip() for t in text.split(",") if t.strip()]
    try:
        values = tuple(float(t) for t in items)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be comma-separated speeds in mm/s, got {text!r}"
        ) from None
    if not values or any(not 0.0 <= v <= 1e6 for v in values):
        raise argparse.ArgumentTypeError(
            f"must be 1 or more speeds in [0, 1e6] mm/s, comma-separated, got {text!r}"
        )
    return values


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "NO"
    return f"{value:.4g}"


def _cmd_analyze(args: argparse.Namespace) -> int:
    from .._version import __version__
    from ..analysis import analyze, presliding_stiffness
    from ..analysis.figures import save_figures
    from ..control import PID
    from ..io import atomic_write_text, staged_directory

    # the controller is designed on --stage; the loop is analysed on --plant (default: the
    # same), e.g. a PID tuned for a rigid stage on a stage with a structural mode
    stage, model = load_stages(args)
    bandwidth_hz, pid_options = pid_design(args)
    pid = PID.for_stage(stage, bandwidth_hz, **pid_options)
    observer = None
    if args.observer != "none":
        from ..analysis import linear_kinds
        from ..studies.controllers import build_compensator
        from ._reproduce import load_compensator, load_configs

        if args.observer == "all":
            constant, adaptive = load_configs(args.observer_config)
            kinds = linear_kinds()
            observer = [
                build_compensator(k, stage, config=constant, adaptive=adaptive) for k in kinds
            ]
        else:  # one kind: its tuned file too (compensator.toml from `tune --compensator`)
            observer = [load_compensator(args.observer, args.observer_config, stage)]
    stiffness = presliding_stiffness(model.friction) if args.friction == "presliding" else 0.0
    speeds = tuple(1e-3 * v for v in args.speeds_mm_s)
    result = analyze(model, pid, observer, speeds=speeds, friction_stiffness=stiffness)
    record = {
        "nanostage_version": __version__,
        "bandwidth_hz": bandwidth_hz,
        **result.to_dict(),
        "observer": args.observer,
        "preset": args.preset,
        "pid_options": pid_options,
        "controller": {
            "kp": pid.kp,
            "ki": pid.ki,
            "kd": pid.kd,
            "derivative_cutoff_hz": pid.derivative_cutoff_hz,
        },
        "stage": stage.to_dict(),
        "analysed_on": model.to_dict(),
    }
    with staged_directory(args.out) as out:
        atomic_write_text(out / "analysis.json", json.dumps(record, indent=2) + "\n")
        figures = save_figures(result.loops, out)
    keys = (
        "stable",
        "crossover_hz",
        "gain_margin_db",
        "phase_margin_deg",
        "disk_margin",
        "peak_sensitivity",
        "peak_complementary",
        "observer_bandwidth_hz",
    )
    width = max(len(label) for label in result.labels)
    print(f"{'loop':<{width}} " + " ".join(f"{k:>12.12}" for k in keys))
    for label, metrics in record["loops"].items():
        print(f"{label:<{width}} " + " ".join(f"{_fmt(metrics[k]):>12}" for k in keys))
    names = ["analysis.json"] + [path.name for _, path, _ in figures]
    print(f"wrote {args.out}/" + ", ".join(names))
    if not all(loop.stable for loop in result.loops):
        print("nanostage: warning: a loop is UNSTABLE (its margins are 0)")
    return 0


def add_parser(sub) -> None:
    """Register ``nanostage analyze`` on the subparsers ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommand registry of the main parser.
    """
    from ..studies import DEFAULT_BANDWIDTH_HZ

    cmd = add_command(
        sub,
        "analyze",
        help="loop analysis: margins, |S|, |T|, |PS|, Bode and Nyquist of the loop",
        description=(
            "Linear analysis of the sampled loop (python-control): the PID designed on the\n"
            "nominal stage, alone and with the linear form of a friction compensator (the\n"
            "Kalman observer's second loop, DOB, ESO, ...), closed around the --plant\n"
            "(docs/analysis.md). Computes per loop the crossover, gain, phase and disk\n"
            "margins and the peaks of |S|, |T| and |PS|; an unstable loop is flagged and has\n"
            "margins 0. Writes analysis.json and the figures (Bode of L, |S| and |T|,\n"
            "Nyquist, |PS|)."
        ),
        examples=[
            "nanostage analyze                  # default stage, 80 Hz PID + observer",
            "nanostage analyze --preset paper-calibrated --friction presliding --out calibrated",
            "nanostage analyze --compensator all --speeds-mm-s 0,0.4 --out all-kinds",
        ],
    )
    cmd.add_argument(
        "--stage",
        type=existing_file,
        help="nominal stage TOML the controller is designed on (default: Stage.default())",
    )
    cmd.add_argument(
        "--plant",
        type=existing_file,
        help="stage TOML the loop is analysed on (default: the --stage one), e.g. a stage "
        "with a structural mode under a PID designed for a rigid --stage",
    )
    add_preset_option(cmd)
    cmd.add_argument(
        "--bandwidth-hz",
        type=number(0, 1e9, low_open=True),
        default=None,
        help=f"PID crossover for PID.for_stage (Hz; default {DEFAULT_BANDWIDTH_HZ:g}, or the "
        "--preset's), within the stage's reachable range "
        "(PID.min_bandwidth_hz to PID.max_bandwidth_hz)",
    )
    from ..analysis import linear_kinds

    cmd.add_argument(
        "--observer",
        "--compensator",
        dest="observer",
        choices=["none", *linear_kinds(), "all"],
        default="kalman",
        metavar="KIND",
        help="compensator whose linear form closes the second loop beside the PID: "
        + ", ".join(["none", *linear_kinds(), "all"])
        + " (--compensator is the same option); kalman: constant R; kalman-adaptive and "
        "kalman-reference: one loop per --speeds-mm-s with R frozen there; all: every "
        "kind with a linear form",
    )
    cmd.add_argument(
        "--observer-config",
        type=existing_file,
        default=None,
        help="observer.toml (from `nanostage tune`), or with one --compensator KIND its "
        "compensator.toml (from `tune --compensator KIND`) (default: the paper's Q and R, "
        "the kind's default design)",
    )
    cmd.add_argument(
        "--speeds-mm-s",
        type=_speeds,
        default=(0.0, 0.02, 0.4),
        help="speeds (mm/s, each in [0, 1e6]) at which a velocity- or reference-scaled R "
        "is frozen, comma-separated (default: 0,0.02,0.4)",
    )
    cmd.add_argument(
        "--friction",
        choices=["none", "presliding"],
        default="none",
        help="friction in the linear plant model: none, or the friction model's "
        "pre-sliding stiffness (N/m) as a spring to ground on the driven body",
    )
    add_out(cmd, "nanostage-analysis", "analysis.json and the figures")
    cmd.set_defaults(func=_cmd_analyze)
