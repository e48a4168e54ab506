"""``nanostage export-c``: the controller side of the loop as C99 for a real-time target.

Writes ``nanostage_controller.h`` and ``nanostage_controller.c`` (the PID, the
compensator and the DAC quantisation with the gains baked in), the folder whole or not at
all.
"""

from __future__ import annotations

import argparse

from ._common import UsageError, add_command, add_out, existing_file, number

#: the names --compensator takes beside the registered kinds: the observer with the
#: velocity-scaled R law of --observer-config (the paper's law if the file has none)
ADAPTIVE = "kalman-adaptive"


def _choices() -> list[str]:
    from ..export import supported_compensators

    names = list(supported_compensators())
    return names + ([ADAPTIVE] if "kalman" in names and ADAPTIVE not in names else [])


def _compensator(args: argparse.Namespace, stage):
    """The compensator --compensator names, built on the nominal stage."""
    from ..compensators import registered

    name = args.compensator
    supported = _choices()
    kinds = registered()
    if name not in supported:
        known = name in kinds or name == "none"
        what = "has no C export" if known else "is not a compensator kind"
        raise UsageError(f"--compensator {name!r} {what}; supported: {', '.join(supported)}")
    if name == "none":
        return None
    if name in ("kalman", ADAPTIVE):
        from ._reproduce import load_configs

        constant, adaptive = load_configs(args.observer_config)
        cfg = adaptive if name == ADAPTIVE else constant
        return cfg.build(stage.mass, stage.force_constant, stage.control_period)
    from ._reproduce import load_compensator

    # the kind's default design, or the tuned one of --observer-config
    return load_compensator(name, args.observer_config, stage)


def _cmd_export(args: argparse.Namespace) -> int:
    from ..control import PID
    from ..export import generate_c
    from ..io import atomic_write_text, staged_directory
    from ._common import load_stages

    stage, _ = load_stages(args)
    pid = PID.for_stage(stage, args.bandwidth_hz)
    compensator = _compensator(args, stage)
    files = generate_c(stage, pid, compensator, precision=args.precision)
    with staged_directory(args.out) as out:
        for name, text in files.items():
            atomic_write_text(out / name, text)
    print(
        f"C99 controller (PID + {args.compensator}, {args.precision}, "
        f"{stage.control_rate:g} Hz): wrote {args.out}/" + ", ".join(files)
    )
    return 0


def add_parser(sub) -> None:
    """Register ``nanostage export-c`` on the subparsers ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommand registry of the main parser.
    """
    from ..studies import DEFAULT_BANDWIDTH_HZ

    exp = add_command(
        sub,
        "export-c",
        help="write the controller (PID, compensator, DAC) as C99: nanostage_controller.h/.c",
        description=(
            "Generates the controller side of the loop as C99 for a real-time target (math.h\n"
            "only, no dynamic memory): the PID designed on the nominal stage (PID.for_stage\n"
            "at --bandwidth-hz), the friction compensator fed forward beside it (the Kalman\n"
            "kinds, DOB, ESO, model feedforward) and the DAC, gains computed here and baked\n"
            "in; ns_controller_step (or ns_controller_step_ref, with the reference's\n"
            "derivatives) is called once per control period. Writes nanostage_controller.h\n"
            "and nanostage_controller.c (docs/export.md)."
        ),
        examples=[
            "nanostage export-c              # PID + Kalman observer into ./nanostage-controller",
            "nanostage export-c --compensator dob --precision float32 --out dob-float32",
            "nanostage export-c --stage my_stage.toml --observer-config tuning/observer.toml",
        ],
    )
    exp.add_argument(
        "--stage",
        type=existing_file,
        help="nominal stage TOML the controller is designed on (default: Stage.default())",
    )
    exp.add_argument(
        "--observer-config",
        type=existing_file,
        default=None,
        help="observer.toml or compensator.toml (from `nanostage tune [--compensator "
        "KIND]`) for the same --compensator (default: the paper's Q and R, the kind's "
        "default design)",
    )
    exp.add_argument(
        "--bandwidth-hz",
        type=number(0, 1e9, low_open=True),
        default=DEFAULT_BANDWIDTH_HZ,
        help="PID crossover for PID.for_stage (Hz), within the stage's reachable range "
        "(PID.min_bandwidth_hz to PID.max_bandwidth_hz: up to 535.8 Hz on the default stage)",
    )
    exp.add_argument(
        "--compensator",
        default="kalman",
        metavar="KIND",
        help="friction compensator fed forward beside the PID: "
        + ", ".join(_choices())
        + " (kalman: constant R; default: kalman)",
    )
    exp.add_argument(
        "--precision",
        choices=["float64", "float32"],
        default="float64",
        help="C arithmetic type; float64: the simulated loop's operations, the same numbers "
        "to the bit under IEEE semantics; float32: the same operations in float",
    )
    add_out(exp, "nanostage-controller", "nanostage_controller.h and nanostage_controller.c")
    exp.set_defaults(func=_cmd_export)
