"""``nanostage friction-tour``: the friction models side by side."""

from __future__ import annotations

import argparse

from ._common import add_command, add_out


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
    tour = add_command(
        sub,
        "friction-tour",
        help="steady-state curves and pre-sliding hysteresis of every model",
        description=(
            "Draws every friction model of nanostage side by side on the default stage's\n"
            "parameters: the steady-state friction against velocity (Coulomb, Stribeck and\n"
            "the dynamic models' sliding curves) and the pre-sliding hysteresis of the\n"
            "dynamic ones (Dahl, LuGre, elasto-plastic, GMS) at velocity reversals. Writes\n"
            "friction_models.png and summary.json; nothing is simulated in closed loop."
        ),
        examples=["nanostage friction-tour --out friction-tour"],
    )
    add_out(tour, "friction-tour", "friction_models.png and summary.json")
    tour.set_defaults(func=_cmd_friction_tour)
