"""``nanostage reproduce``: the founding paper's whole study, with figures and a report."""

from __future__ import annotations

import argparse
import csv
import io
import json
from pathlib import Path
from typing import Any

from ._common import Progress, existing_file, number, out_dir


def _csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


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


def _sine_pairs(rep):
    """``(frequency_hz, amplitude_m, pid_nrmse, pid+kf_nrmse)`` over the paper's grid."""
    from ..experiments import paper

    return [
        (f, a, rep.nrmse("sine", "pid", f, a), rep.nrmse("sine", "pid+kf", f, a))
        for f in paper.SINE_FREQUENCIES_HZ
        for a in paper.SINE_AMPLITUDES_M
    ]


def headline(rep) -> dict[str, Any]:
    """The study's headline figures for ``summary.json``.

    Parameters
    ----------
    rep : Reproduction
        The study.

    Returns
    -------
    dict
        NRMSE at 0.5 Hz / 2000 nm, the linear move's NRMSE per controller and the ratios.
    """
    pid = rep.nrmse("sine", "pid", 0.5, 2e-6)
    kf = rep.nrmse("sine", "pid+kf", 0.5, 2e-6)
    lin = {row["controller"]: row["nrmse_percent"] for row in rep.linear_rows()}
    sine_ratios = [pid_ / kf_ for _, _, pid_, kf_ in _sine_pairs(rep)]
    return {
        "sine_0p5hz_2000nm_nrmse_percent": {"pid": pid, "pid+kf": kf},
        "sine_0p5hz_2000nm_ratio": pid / kf,
        "sine_ratio_min": min(sine_ratios),
        "sine_ratio_max": max(sine_ratios),
        "linear_nrmse_percent": lin,
        "linear_ratio_constant_r": lin["pid"] / lin["pid+kf"],
        "linear_ratio_adaptive_r": lin["pid"] / lin["pid+kf-adaptive"],
        "all_stable": all(o.stable for o in rep.outcomes),
    }


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .. import __version__
    from ..experiments.constant_r import constant_r_study
    from ..experiments.reproduce import paper_runs, reproduce
    from ..io import atomic_write_text, staged_directory
    from ..report.html import comparison_rows, write_report
    from ..report.paper_figures import save_paper_figures
    from ..stage import Stage

    stage = Stage.from_toml(args.stage) if args.stage else Stage.default()
    constant, adaptive = load_configs(args.observer_config)
    bar = Progress(len(paper_runs()) + 1, "reproduce")
    rep = reproduce(
        stage,
        config=constant,
        adaptive=adaptive,
        bandwidth_hz=args.bandwidth_hz,
        seed=args.seed,
        workers=args.workers,
        progress=lambda o: bar.step(o.spec.name),
    )
    study = constant_r_study(stage, bandwidth_hz=args.bandwidth_hz, seed=args.seed)
    bar.step("constant-R study")
    summary = {
        "nanostage_version": __version__,
        **headline(rep),
        "comparison_with_paper": comparison_rows(rep),
        "sine_metric_window": "periods 2-3 of 3 (the first period is the start-up transient)",
        "linear_metric_window": "the whole move, rests included",
        "bandwidth_hz": rep.bandwidth_hz,
        "seed": rep.seed,
        "wall_time_s": rep.wall_time_s,
        "observer": {
            "constant": constant.to_dict()["observer"],
            "adaptive": adaptive.to_dict()["observer"],
        },
        "controller": {
            "kp": rep.pid.kp,
            "ki": rep.pid.ki,
            "kd": rep.pid.kd,
            "derivative_cutoff_hz": rep.pid.derivative_cutoff_hz,
        },
        "stage": stage.to_dict(),
        "constant_r_study": study.rows(),
    }
    with staged_directory(args.out) as out:
        figures = save_paper_figures(rep, out)
        figures.update(study.save_figures(out))
        atomic_write_text(out / "sine_nrmse.csv", _csv(rep.sine_rows()))
        atomic_write_text(out / "linear.csv", _csv(rep.linear_rows()))
        atomic_write_text(out / "summary.json", json.dumps(summary, indent=2, default=str) + "\n")
        write_report(
            rep,
            figures,
            out / "report.html",
            extra_sections=[("Constant R at speed", study.to_html())],
        )
    _print_table(rep, summary)
    print(
        f"wrote {args.out}/report.html, summary.json, sine_nrmse.csv, linear.csv and "
        f"{len(figures)} figures ({rep.wall_time_s:.1f} s of simulation)"
    )
    return 0


def _print_table(rep, summary: dict[str, Any]) -> None:
    print(f"{'f (Hz)':>6} {'a (nm)':>7} {'PID %':>9} {'PID+KF %':>9} {'ratio':>6}")
    for f, a, pid, kf in _sine_pairs(rep):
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
    from ..experiments.paper import DEFAULT_BANDWIDTH_HZ

    rep = sub.add_parser("reproduce", help="the founding paper's study: tables, figures, report")
    rep.add_argument("--stage", type=existing_file, help="stage TOML (default: Stage.default())")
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
        help="processes (default: the CPU count)",
    )
    rep.add_argument("--out", type=out_dir, default=Path("reproduction"))
    rep.set_defaults(func=_cmd_reproduce)
