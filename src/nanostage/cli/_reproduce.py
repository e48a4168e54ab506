"""``nanostage reproduce``: the founding paper's whole study, with figures and a report."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ._common import (
    Progress,
    add_command,
    add_out,
    add_preset_option,
    add_seed,
    existing_file,
    file_link,
    load_stages,
    number,
    pid_design,
    stage_label,
)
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


def load_compensator(kind: str, path: Path | None, stage):
    """The compensator ``kind`` designed on ``stage``, with ``--observer-config``'s design.

    ``kalman`` and ``kalman-adaptive`` read the file as :func:`load_configs` does; every
    other kind reads an ``observer.toml`` (the Kalman kinds: its Q, R and, when it is
    the kind's own, its R law) or a ``compensator.toml`` of the same kind (from
    ``nanostage tune --compensator KIND``); without a file, the kind's default design.

    Parameters
    ----------
    kind : str
        A compensator kind or ``"none"``.
    path : pathlib.Path or None
        The file.
    stage : Stage
        The nominal stage.

    Returns
    -------
    Compensator or None
        None for ``"none"``.
    """
    from ..compensators import design_for, load_design
    from ..studies.controllers import build_compensator

    if kind in ("none", "kalman", "kalman-adaptive") or path is None:
        constant, adaptive = load_configs(path)
        return build_compensator(kind, stage, config=constant, adaptive=adaptive)
    try:
        return design_for(kind, stage, load_design(path))
    except ValueError as exc:
        text = str(exc)
        prefix = f"--observer-config {path}"
        raise ValueError(
            f"{prefix}: {text[len(str(path)) + 2 :] if text.startswith(str(path)) else text} "
            f"(--compensator {kind})"
        ) from None


def _kinds() -> tuple[str, ...]:
    from ..studies.controllers import compensator_kinds

    return compensator_kinds()[1:]


def _compensators(text: str) -> tuple[str, ...] | str:
    if text.strip() == "all":
        return "all"
    items = tuple(t.strip() for t in text.split(",") if t.strip())
    bad = [t for t in items if t not in _kinds()]
    if not items or bad:
        raise argparse.ArgumentTypeError(
            f"must be all or a comma-separated list of {','.join(_kinds())}, got {text!r}"
        )
    return items


def _design_file(text: str) -> tuple[str, Path]:
    """``KIND=FILE`` of ``--compensator-config``: a further kind and an existing file."""
    kind, sep, name = text.partition("=")
    kinds = [k for k in _kinds() if k not in ("kalman", "kalman-adaptive")]
    if not sep or kind.strip() not in kinds:
        raise argparse.ArgumentTypeError(
            f"must be KIND=FILE with KIND one of {', '.join(kinds)} (kalman and "
            f"kalman-adaptive take --observer-config), got {text!r}"
        )
    return kind.strip(), existing_file(name)


def load_designs(pairs, extras: tuple[str, ...], stage) -> dict:
    """The designs of ``--compensator-config`` by kind, each checked on ``stage``."""
    from ..compensators import design_for, load_design

    designs = {}
    for kind, path in pairs or ():
        where = f"--compensator-config {kind}={path}"
        if kind not in extras:
            listed = ", ".join(extras) or "none but the paper's"
            raise ValueError(f"{where}: {kind} is not among --compensators ({listed}); add it")
        if kind in designs:
            raise ValueError(f"{where}: a second file for {kind}")
        try:
            designs[kind] = load_design(path)
            design_for(kind, stage, designs[kind])
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
    return designs


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from ..studies import progress_steps, reproduce, side_from_preset
    from ..studies.paper.runs import extra_kinds

    stage, plant = load_stages(args)
    bandwidth_hz, pid_options = pid_design(args)
    label = stage_label(args)
    constant, adaptive = load_configs(args.observer_config)
    beside = [] if args.beside == "none" or args.beside == label else [args.beside]
    others = tuple(side_from_preset(name) for name in beside)
    extras = extra_kinds(args.compensators)
    designs = load_designs(args.compensator_config, extras, stage)
    bar = Progress(progress_steps(others=len(others), compensators=len(extras)), "reproduce")
    with scheduler_executor(args.scheduler) as executor:
        done = reproduce(
            stage,
            plant=plant,
            config=constant,
            adaptive=adaptive,
            bandwidth_hz=bandwidth_hz,
            seed=args.seed,
            workers=args.workers,
            executor=executor,
            progress=bar.step,
            out=args.out,
            label=label,
            pid_options=pid_options,
            others=others,
            compensators=extras,
            designs=designs,
        )
    rep = done["paper"]
    _print_table(rep, done.summary)
    for name, side in done.summary["stages"].items():
        c = side["verdicts"]
        print(
            f"{name}: {c['reproduced']} reproduced, {c['partly']} partly, "
            f"{c['not_reproduced']} not reproduced (paper: 8.42 % -> 0.56 %; here "
            f"{side['sine_0p5hz_2000nm_nrmse_percent']['pid']:.3g} % -> "
            f"{side['sine_0p5hz_2000nm_nrmse_percent']['pid+kf']:.3g} %)"
        )
    for kind, head in done.summary.get("compensators", {}).items():
        print(
            f"{kind}: sine 0.5 Hz / 2000 nm {head['sine_0p5hz_2000nm_nrmse_percent']:.3g} %, "
            f"sine-grid geometric mean {head['sine_geometric_mean_nrmse_percent']:.3g} %, "
            f"linear move {head['linear_nrmse_percent']:.3g} %, "
            f"stable {'yes' if head['all_stable'] else 'NO'}"
        )
    figures = sum(len(section.figures) for section in done.sections)
    print(
        f"wrote {args.out}/: report.html, summary.json, sine_nrmse.csv, linear.csv and "
        f"{figures} figures (paper study: {rep.wall_time_s:.1f} s wall time)"
    )
    print(f"report: {file_link(Path(args.out) / 'report.html')}")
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
    from .. import presets
    from ..studies import DEFAULT_BANDWIDTH_HZ

    rep = add_command(
        sub,
        "reproduce",
        help="the founding paper's study: tables, figures, report",
        description=(
            "Runs the founding paper's whole study on the stage: 12 sines (0.5, 1, 1.5 Hz x\n"
            "1000 to 10000 nm) with the PID alone and with the observer, the 10 mm linear move\n"
            "with each controller, and the constant-R study at speed; --compensators adds\n"
            "further compensators (dob, eso, ...) on the same sines and move. Writes\n"
            "sine_nrmse.csv, linear.csv, the counterparts of the paper's Figs. 3-10,\n"
            "summary.json and report.html (one offline file: every result beside the\n"
            "paper's, with a verdict)."
        ),
        examples=[
            "nanostage reproduce                       # default stage, all CPUs, ./reproduction",
            "nanostage reproduce --stage my_stage.toml --bandwidth-hz 120 --out my-study",
            "nanostage reproduce --observer-config tuning/observer.toml --workers 2",
            "nanostage reproduce --compensators dob,eso --beside none --out with-dob-eso",
            "nanostage reproduce --compensators dob --compensator-config "
            "dob=tuned/compensator.toml",
        ],
    )
    rep.add_argument(
        "--stage",
        type=existing_file,
        help="nominal stage TOML, the controllers' design model (default: Stage.default())",
    )
    rep.add_argument(
        "--plant", type=existing_file, help="stage TOML of the simulated plant (default: --stage)"
    )
    add_preset_option(rep)
    rep.add_argument(
        "--beside",
        choices=("none", *presets.names()),
        default="paper-calibrated",
        help="preset whose stage the paper study also runs on, shown side by side with "
        "the main stage and the paper (default: paper-calibrated; none: only the main stage)",
    )
    rep.add_argument(
        "--observer-config",
        type=existing_file,
        default=None,
        help="observer.toml (from `nanostage tune`) (default: the paper's Q, R)",
    )
    rep.add_argument(
        "--compensators",
        type=_compensators,
        default=("kalman", "kalman-adaptive"),
        metavar="LIST",
        help="compensator kinds run on the paper's 12 sines and linear move beside the "
        "paper's controllers, comma-separated, or all: "
        + ", ".join(_kinds())
        + "; each further kind adds its rows to sine_nrmse.csv and linear.csv (controller "
        "column: the kind), a figure and a summary entry, designed by its kind's default "
        "(or --compensator-config's) "
        "on the nominal stage; the verdicts stay about the paper's controllers "
        "(default: kalman,kalman-adaptive, the paper's own runs)",
    )
    rep.add_argument(
        "--compensator-config",
        type=_design_file,
        action="append",
        default=None,
        metavar="KIND=FILE",
        help="a further kind of --compensators run with a file's design instead of its "
        "default: the compensator.toml or observer.toml that `nanostage tune "
        "--compensator KIND` wrote; repeat for several kinds (default: none)",
    )
    rep.add_argument(
        "--bandwidth-hz",
        type=number(0, 625, low_open=True),
        default=None,
        help=f"PID crossover (Hz; default {DEFAULT_BANDWIDTH_HZ:g}, or the --preset's)",
    )
    add_seed(rep)
    rep.add_argument(
        "--workers",
        type=number(1, 64, integer=True),
        default=None,
        help="worker processes, 1 to 64 (default: the CPU count); ignored with --scheduler",
    )
    add_scheduler_option(rep)
    add_out(rep, "reproduction", "the tables, figures, summary.json and report.html")
    rep.set_defaults(func=_cmd_reproduce)
