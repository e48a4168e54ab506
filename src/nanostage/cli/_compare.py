"""``nanostage compare``: every friction compensator on the same stage and trajectories.

Writes ``compare.csv`` (one row per compensator and trajectory), ``summary.json`` (the rows,
the geometric means, the stage and PID design), ``report.html`` and two figures, the
folder whole or not at all.
"""

from __future__ import annotations

import argparse
import json

from ._common import (
    Progress,
    add_command,
    add_out,
    add_preset_option,
    add_seed,
    existing_file,
    load_stages,
    number,
    pid_design,
    stage_label,
)


def _list(allowed_fn, what: str):
    def parse(text: str) -> tuple[str, ...]:
        allowed = allowed_fn()
        items = tuple(x.strip() for x in text.split(",") if x.strip())
        if text.strip() == "all":
            return tuple(allowed)
        bad = [x for x in items if x not in allowed]
        if not items or bad:
            raise argparse.ArgumentTypeError(
                f"{what} must be 'all' or a comma-separated list of {', '.join(allowed)}, "
                f"got {text!r}"
            )
        return tuple(dict.fromkeys(items))

    return parse


def _kinds() -> tuple[str, ...]:
    from ..studies.controllers import compensator_kinds

    return compensator_kinds()


def _trajectory_sets() -> tuple[str, ...]:
    return ("sine-grid", "linear")


def _cmd_compare(args: argparse.Namespace) -> int:
    from .._version import __version__
    from ..io import atomic_write_text, staged_directory
    from ..report.html import write_page
    from ..studies._study import Setup
    from ..studies.compare import CompareStudy

    stage, plant = load_stages(args)
    bandwidth_hz, pid_options = pid_design(args)
    study = CompareStudy(compensators=args.compensators, trajectories=args.trajectories)
    bar = Progress(study.steps, "compare")
    setup = Setup(
        stage=stage,
        plant=plant,
        bandwidth_hz=bandwidth_hz,
        seed=args.seed,
        workers=args.workers,
        progress=bar.step,
        label=stage_label(args),
        pid_options=pid_options,
    )
    result = study.run(setup)
    summary = {
        **result.summary(),
        "preset": args.preset,
        "bandwidth_hz": bandwidth_hz,
        "pid_options": pid_options,
        "seed": args.seed,
        "stage": stage.to_dict(),
        "plant": plant.to_dict(),
        "nanostage_version": __version__,
    }
    with staged_directory(args.out) as out:
        section = result.save(out)
        atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
        write_page(
            out / "report.html", "nanostage compare", [section], meta=f"nanostage {__version__}"
        )
    geo = result.geo_mean()
    width = max(len(k) for k in geo)
    for kind, value in geo.items():
        print(f"  {kind:<{width}}  geo-mean NRMSE {value:.4g} %")
    print(f"wrote {args.out}/compare.csv, summary.json, report.html, 2 figures")
    return 0


def add_parser(sub) -> None:
    """Register ``compare``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommand registry of the main parser.
    """
    from ..studies import DEFAULT_BANDWIDTH_HZ

    cmp_ = add_command(
        sub,
        "compare",
        help="every friction compensator on the same stage and trajectories",
        description=(
            "Runs each friction compensator (the PID alone, the Kalman observer with constant\n"
            "and adaptive R, and the other registered kinds) beside the same PID, designed on\n"
            "the nominal stage, on the paper's 12 sines (0.5, 1, 1.5 Hz x 1000 to 10000 nm)\n"
            "and the 10 mm linear move, simulated on the --plant. Writes compare.csv (NRMSE,\n"
            "rms and peak error per run), summary.json (with geometric-mean NRMSE per\n"
            "compensator), report.html and two figures."
        ),
        examples=[
            "nanostage compare                        # every compensator, all CPUs, ./compare",
            "nanostage compare --compensators none,kalman --trajectories linear --workers 2",
            "nanostage compare --preset paper-calibrated --out compare-calibrated",
        ],
    )
    cmp_.add_argument(
        "--stage",
        type=existing_file,
        help="nominal stage TOML, the controllers' design model (default: Stage.default())",
    )
    cmp_.add_argument(
        "--plant", type=existing_file, help="stage TOML of the simulated plant (default: --stage)"
    )
    add_preset_option(cmp_)
    cmp_.add_argument(
        "--compensators",
        type=_list(_kinds, "--compensators"),
        default=_kinds(),
        metavar="KINDS",
        help="'all' or a comma-separated list of " + ", ".join(_kinds()) + " ('none': the "
        "PID alone) (default: all)",
    )
    cmp_.add_argument(
        "--trajectories",
        type=_list(_trajectory_sets, "--trajectories"),
        default=_trajectory_sets(),
        metavar="SETS",
        help="comma-separated: sine-grid (the paper's 3 x 4 sines), linear (the 10 mm "
        "move) (default: both)",
    )
    cmp_.add_argument(
        "--bandwidth-hz",
        type=number(0, 625, low_open=True),
        default=None,
        help=f"PID crossover (Hz; default {DEFAULT_BANDWIDTH_HZ:g}, or the --preset's), "
        "within the stage's reachable range",
    )
    add_seed(cmp_)
    cmp_.add_argument(
        "--workers",
        type=number(1, 256, integer=True),
        default=None,
        help="worker processes, 1 to 256 (default: the CPU count)",
    )
    add_out(cmp_, "compare", "compare.csv, summary.json, report.html and the figures")
    cmp_.set_defaults(func=_cmd_compare)
