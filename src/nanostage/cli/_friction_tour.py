"""``nanostage friction-tour``: the friction models side by side."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import out_dir


def _cmd_friction_tour(args: argparse.Namespace) -> int:
    from ..studies.friction_tour import friction_tour

    friction_tour(out=args.out)
    print(f"wrote {args.out}/friction_models.png and {args.out}/summary.json")
    return 0


def add_parser(sub) -> None:
    """Register ``nanostage friction-tour`` on the subparsers ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommand registry of the main parser.
    """
    tour = sub.add_parser(
        "friction-tour", help="steady-state curves and pre-sliding hysteresis of every model"
    )
    tour.add_argument("--out", type=out_dir, default=Path("friction-tour"))
    tour.set_defaults(func=_cmd_friction_tour)
