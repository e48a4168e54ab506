"""``nanostage compare``: every friction compensator on the same stage and trajectories."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ._common import Progress, existing_file, load_stages, number, out_dir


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
    study = CompareStudy(compensators=args.compensators, trajectories=args.trajectories)
    bar = Progress(study.steps, "compare")
    setup = Setup(
        stage=stage,
        plant=plant,
        bandwidth_hz=args.bandwidth_hz,
        seed=args.seed,
        workers=args.workers,
        progress=bar.step,
    )
    result = study.run(setup)
    with staged_directory(args.out) as out:
        section = result.save(out)
        atomic_write_text(out / "summary.json", json.dumps(result.summary(), indent=2) + "\n")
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

    cmp_ = sub.add_parser(
        "compare", help="every friction compensator on the same stage and trajectories"
    )
    cmp_.add_argument(
        "--stage",
        type=existing_file,
        help="nominal stage TOML, the controllers' design model (default: Stage.default())",
    )
    cmp_.add_argument(
        "--plant", type=existing_file, help="stage TOML of the simulated plant (default: --stage)"
    )
    cmp_.add_argument(
        "--compensators",
        type=_list(_kinds, "--compensators"),
        default=_kinds(),
        help="'all' or a comma-separated list of compensator kinds, 'none' for the PID "
        "alone (default: all)",
    )
    cmp_.add_argument(
        "--trajectories",
        type=_list(_trajectory_sets, "--trajectories"),
        default=_trajectory_sets(),
        help="comma-separated: sine-grid (the paper's 3 x 4 sines), linear (the 10 mm "
        "move) (default: both)",
    )
    cmp_.add_argument(
        "--bandwidth-hz",
        type=number(0, 625, low_open=True),
        default=DEFAULT_BANDWIDTH_HZ,
        help=f"PID crossover (Hz, default {DEFAULT_BANDWIDTH_HZ:g})",
    )
    cmp_.add_argument(
        "--seed", type=number(0, 2**32 - 1, integer=True), default=0, help="noise seed (default 0)"
    )
    cmp_.add_argument(
        "--workers",
        type=number(1, 256, integer=True),
        default=None,
        help="processes (default: the CPU count)",
    )
    cmp_.add_argument(
        "--out", type=out_dir, default=Path("compare"), help="output folder (default: compare)"
    )
    cmp_.set_defaults(func=_cmd_compare)
