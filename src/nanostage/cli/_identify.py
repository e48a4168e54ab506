"""``nanostage identify``: mass and friction models from a log, with cross-validation."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ._common import (
    Progress,
    UsageError,
    add_command,
    add_out,
    existing_file,
    file_link,
    number,
)
from ._estimate import (
    about,
    add_log_arguments,
    command_signal_warning,
    force_constant_for,
    force_constant_n_per_a,
    load_log_from_args,
    observer_config_from_args,
    open_fraction,
    print_warnings,
)

STAGE_MODELS = ("coulomb-viscous", "stribeck", "lugre", "gms")


def _logs(args: argparse.Namespace):
    log = load_log_from_args(args)
    k = force_constant_for(log, args.force_constant)
    validation = None
    if args.validate is not None:
        validation = load_log_from_args(args, args.validate)
        if validation.input_kind != log.input_kind:
            raise UsageError(
                f"--validate log has a {validation.input_kind} input, LOG has a {log.input_kind}"
            )
    elif args.validate_split is not None:
        from ..io.logs import MIN_SAMPLES

        n = log.n_samples
        log, validation = log.split(args.validate_split)
        if min(log.n_samples, validation.n_samples) < MIN_SAMPLES:
            raise UsageError(
                f"--validate-split {args.validate_split:g} cuts the {n} rows of "
                f"{Path(args.log).name} into {log.n_samples} and {validation.n_samples}; each "
                f"part needs at least {MIN_SAMPLES}"
            )
    return log, validation, k


def _check_decimate(args: argparse.Namespace, log) -> None:
    """``--decimate`` needs the derivative filter's cutoff below ``fs / (2 decimate)``."""
    from ..identify.idim import default_cutoff

    if args.decimate == 1:
        return
    fc = args.cutoff_hz if args.cutoff_hz is not None else default_cutoff(log.position, log.period)
    limit = 0.5 / (log.period * args.decimate)
    if fc >= limit:
        given = "--cutoff-hz" if args.cutoff_hz is not None else "the default rule"
        raise UsageError(
            f"--decimate {args.decimate}: the derivative-filter cutoff {fc:.4g} Hz ({given}) "
            f"must be below fs / (2 x {args.decimate}) = {limit:.4g} Hz for "
            f"{Path(args.log).name}; lower --decimate or --cutoff-hz"
        )


def _draw(job: tuple[Callable[..., Any], tuple, Path]) -> Path:
    """Draw one figure and write it as PNG (a worker of :func:`_cmd_identify`)."""
    from ..report.plotting import save_png

    func, fargs, path = job
    return save_png(func(*fargs), path)


def _cmd_identify(args: argparse.Namespace) -> int:
    from .._version import __version__
    from ..identify.figures import (
        plot_dynamic_fit,
        plot_friction_time,
        plot_idim,
        plot_presliding,
        plot_stribeck,
        plot_validation,
    )
    from ..identify.pipeline import identify
    from ..identify.plausibility import friction_against_weight
    from ..identify.report import write_identification_report
    from ..io import atomic_write_text, staged_directory
    from ..parallel import parallel_map

    steps = Progress(0, "identify")

    log, validation, k = _logs(args)
    if args.cutoff_hz is not None and args.cutoff_hz >= 0.5 / log.period:
        raise UsageError(
            f"--cutoff-hz must be below the Nyquist frequency {0.5 / log.period:g} Hz of "
            f"{Path(args.log).name}, got {args.cutoff_hz:g}"
        )
    config = observer_config_from_args(args)
    with about(Path(args.log).name):
        _check_decimate(args, log)
        ident = identify(
            log,
            force_constant=k,
            cutoff_hz=args.cutoff_hz,
            velocity_threshold=args.velocity_threshold,
            decimate=args.decimate,
            observer_config=config,
            validation_log=validation,
            progress=steps.note,
        )
        stage = ident.stage(args.model)
    steps.note("figures and report")
    est = ident.estimate
    # caption -> (file, drawing function, its arguments); drawn in the staged folder
    figures: dict[str, tuple[str, Callable[..., Any], tuple]] = {
        "IDIM-LS: measured and modelled force": ("idim.png", plot_idim, (ident.idim,)),
        "Friction vs velocity with the fitted models": (
            "stribeck.png",
            plot_stribeck,
            (est, ident.fits),
        ),
        "Friction around reversals": ("presliding.png", plot_presliding, (est,)),
        "Friction over time": ("friction_time.png", plot_friction_time, (est,)),
    }
    for name in ("lugre", "gms"):
        if name in ident.fits:
            figures[f"{name} fit over time"] = (
                f"fit_{name}.png",
                plot_dynamic_fit,
                (ident.fits[name],),
            )
    if ident.validations:
        figures["Cross-validation"] = ("validation.png", plot_validation, (ident.validations,))
    warnings = [command_signal_warning(args, log), friction_against_weight(ident.idim)]
    with staged_directory(args.out) as out:
        atomic_write_text(out / "identification.json", ident.to_json())
        stage.to_toml(out / "stage.toml")
        est.config.to_toml(out / "observer.toml")
        # the figures are independent: drawn by forked workers, one per CPU (rendering is
        # most of their cost; each worker gets only its figure's data). matplotlib is
        # imported here first, once, for the workers to inherit: imported by each, on a
        # busy machine, it cost more than the parallel drawing saved.
        import matplotlib.backends.backend_agg
        import matplotlib.figure  # noqa: F401

        parallel_map(
            _draw,
            [(func, fargs, out / fname) for fname, func, fargs in figures.values()],
        )
        write_identification_report(
            out / "report.html",
            ident,
            {caption: out / fname for caption, (fname, _, _) in figures.items()},
            args.model,
            [w for w in warnings if w],
            meta=f"nanostage {__version__}",
        )
    print_warnings(warnings)
    v = ident.idim.values
    print(
        f"IDIM-LS: M = {v['mass_kg']:.5g} kg, Fv = {v['viscous_n_s_per_m']:.5g} N s/m, "
        f"Fc = {v['coulomb_force_n']:.5g} N, offset = {v['offset_n']:.4g} N "
        f"(cutoff {ident.idim.cutoff_hz:.3g} Hz)"
    )
    for name, fit in ident.fits.items():
        line = f"{name:>16}: RMS residual {fit.rms_residual:.4g} N"
        if name in ident.validations:
            val = ident.validations[name]
            line += (
                f"; validation RMS error {val.rms_error:.4g} N ({100 * val.relative_error:.2f} %)"
            )
        print(line)
    names = ", ".join(fname for fname, _, _ in figures.values())
    print(
        f"wrote {args.out}/: identification.json, stage.toml ({args.model} model), "
        f"observer.toml, report.html and {len(figures)} figures ({names})"
    )
    print(f"report: {file_link(Path(args.out) / 'report.html')}")
    return 0


def add_parser(sub) -> None:
    """Register ``nanostage identify`` on the subparsers ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommand registry of the main parser.
    """
    p = add_command(
        sub,
        "identify",
        help="mass and friction (Coulomb-viscous, Stribeck, LuGre, GMS) from a measured log",
        description=(
            "Fits mass, Coulomb and viscous friction and a force offset to a measured log by\n"
            "inverse-dynamic least squares (IDIM-LS), then Stribeck, LuGre and GMS parameters\n"
            "to the friction the observer and smoother estimate, with standard errors and fit\n"
            "quality; checks the values for plausibility (a unit error shows as an implausible\n"
            "mass). Writes identification.json, a stage.toml that simulate and reproduce read,\n"
            "observer.toml, the figures and report.html; with --validate or --validate-split\n"
            "also the identified model's error on held-out data."
        ),
        examples=[
            "nanostage identify DATA_EMPS.mat --time-column t --position-column qm "
            "--force-column vir --force-scale gtau --validate-split 0.5",
            "nanostage identify log.csv --position-unit nm --model lugre --out ident",
        ],
    )
    add_log_arguments(p)
    p.add_argument(
        "--model",
        choices=STAGE_MODELS,
        default="coulomb-viscous",
        help="friction model written to stage.toml (all are fitted)",
    )
    p.add_argument(
        "--force-constant",
        type=force_constant_n_per_a,
        default=None,
        help="motor force constant (N/A) (default: none; needed with --current-column)",
    )
    p.add_argument(
        "--cutoff-hz",
        type=number(0, 1e6, low_open=True),
        default=None,
        help="derivative-filter cutoff (Hz; default: where the acceleration spectrum "
        "meets the position-noise floor, at most fs/4)",
    )
    p.add_argument(
        "--velocity-threshold",
        type=number(0, 1e3),
        default=None,
        help="IDIM-LS leaves out samples slower than this (m/s; default 1 %% of the largest speed)",
    )
    p.add_argument(
        "--decimate",
        type=number(1, 100, integer=True),
        default=1,
        help="IDIM-LS decimation after parallel filtering (default 1: none)",
    )
    p.add_argument(
        "--observer-config",
        type=existing_file,
        default=None,
        help="observer.toml (default: tuning derived from the log)",
    )
    val = p.add_mutually_exclusive_group()
    val.add_argument(
        "--validate",
        type=existing_file,
        metavar="LOG2",
        default=None,
        help="cross-validate on a second log, same columns and units (default: none)",
    )
    val.add_argument(
        "--validate-split",
        type=open_fraction,
        default=None,
        metavar="FRACTION",
        help="identify on the first FRACTION of LOG, validate on the rest (default: no validation)",
    )
    add_out(p, "identify-output", "identification.json, stage.toml, the figures and report")
    p.set_defaults(func=_cmd_identify)
