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


def _load_matplotlib() -> None:
    """The figure worker's first job, run while the log is read and fitted: import
    matplotlib's Agg figure and the figure code, and render one title (loads the font),
    so that the first figure pays none of it."""
    from ..identify import figures  # noqa: F401
    from ..report.plotting import new_figure

    fig, axes = new_figure((6.5, 4.5), 1, 1)
    axes[0, 0].set_title("warm-up")
    fig.canvas.draw()


def _draw(job: tuple[Callable[..., Any], tuple]) -> bytes:
    """The PNG of one figure ``func(*fargs)``, as ``save_png`` renders it."""
    from ..report.plotting import png_bytes

    func, fargs = job
    return png_bytes(func(*fargs))


def _draw_batch(jobs: list[tuple[Callable[..., Any], tuple]]) -> list[bytes]:
    """In the figure worker: one figure drawn here, several by processes forked from here
    (matplotlib already imported), one per CPU."""
    from ..parallel import parallel_map

    return [_draw(jobs[0])] if len(jobs) == 1 else parallel_map(_draw, jobs)


class _Figures:
    """The run's figures, each drawn as soon as its data exist.

    One worker is forked when the command starts; it reads the log (:func:`_cmd_identify`)
    and imports matplotlib while this process imports SciPy and fits the log
    (:func:`_load_matplotlib`), then draws each figure handed to it
    while the later fits run. The figures of the last results are handed over together at
    the end and drawn in parallel by processes the worker forks (they inherit its
    matplotlib: one import in all). The worker gets only a figure's data and sends back
    the PNG's bytes; :meth:`write` writes them into the staged folder, so nothing is
    written outside it. Without ``fork`` the figures are drawn here, in :meth:`write`.
    """

    def __init__(self, pool, shown: str = "") -> None:
        self.pool = pool
        self.shown = shown  # the output folder, for messages
        self.files: dict[str, str] = {}  # caption -> file name
        self.pending: list[tuple[list[str], Any]] = []  # (file names, future or jobs)
        if pool is not None:
            self.pending.append(([], pool.submit(_load_matplotlib)))

    def add(self, *figures: tuple[str, str, Callable[..., Any], tuple]) -> None:
        """Start drawing ``(caption, file name, function, arguments)`` figures (together
        in parallel when several are given)."""
        jobs = [(func, fargs) for _, _, func, fargs in figures]
        for caption, fname, _, _ in figures:
            self.files[caption] = fname
        names = [fname for _, fname, _, _ in figures]
        if self.pool is None:
            self.pending.append((names, jobs))
            return
        from concurrent.futures.process import BrokenProcessPool

        try:
            self.pending.append((names, self.pool.submit(_draw_batch, jobs)))
        except BrokenProcessPool:  # the worker died before: the run cannot finish
            raise _worker_died(f"drew {', '.join(names)}", self.shown) from None

    def write(self, out: Path, order: tuple[str, ...]) -> dict[str, Path]:
        """Write every figure into ``out`` (the staging folder); caption -> path, the
        captions in ``order``."""
        from ..io import atomic_write_bytes

        for names, job in self.pending:
            if self.pool is None:
                pngs = [_draw(j) for j in job]
            else:
                pngs = _result(job, f"drew {', '.join(names) or 'anything'}", self.shown)
            for fname, png in zip(names, pngs or [], strict=False):
                atomic_write_bytes(out / fname, png)
        return {c: out / self.files[c] for c in order if c in self.files}


def _result(future, what: str, out) -> Any:
    """The worker's result; its death (killed, out of memory) as one line naming ``out``
    (exit status 2), not a traceback."""
    from concurrent.futures.process import BrokenProcessPool

    try:
        return future.result()
    except BrokenProcessPool:
        raise _worker_died(what, out) from None


def _worker_died(what: str, out) -> OSError:
    import errno

    return OSError(errno.ECHILD, f"the figure worker ended before it {what}", str(out))


#: the report's order of the figures, whatever order they are drawn in
CAPTIONS = (
    "IDIM-LS: measured and modelled force",
    "Friction vs velocity with the fitted models",
    "Friction around reversals",
    "Friction over time",
    "lugre fit over time",
    "gms fit over time",
    "Cross-validation",
)


def _cmd_identify(args: argparse.Namespace) -> int:
    from .. import parallel
    from .._signals import deferred

    if not parallel.can_fork():
        return _identify_with(args, _logs(args), _Figures(None))

    # one worker, forked first: it reads the log (scipy.io), then imports matplotlib
    # while this process imports IDIM-LS's filters (scipy.signal, the longest import)
    # and fits the log; then it draws the figures
    with parallel.forked_pool(1) as pool:
        with deferred():  # the worker forks in submit: no signal may land in the fork
            logs = pool.submit(_logs, args)
        figures = _Figures(pool, str(args.out))
        import scipy.signal  # noqa: F401

        read = _result(logs, f"read {Path(args.log).name}", args.out)
        return _identify_with(args, read, figures)


def _identify_with(args: argparse.Namespace, logs: tuple, figures: _Figures) -> int:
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

    steps = Progress(0, "identify")

    log, validation, k = logs
    if args.cutoff_hz is not None and args.cutoff_hz >= 0.5 / log.period:
        raise UsageError(
            f"--cutoff-hz must be below the Nyquist frequency {0.5 / log.period:g} Hz of "
            f"{Path(args.log).name}, got {args.cutoff_hz:g}"
        )
    config = observer_config_from_args(args)

    def ready(name: str, result: Any) -> None:
        # each figure as soon as its data exist (figures.add starts drawing it)
        if name == "idim":
            figures.add((CAPTIONS[0], "idim.png", plot_idim, (result,)))
        elif name == "estimate":
            figures.add((CAPTIONS[2], "presliding.png", plot_presliding, (result,)))
            figures.add((CAPTIONS[3], "friction_time.png", plot_friction_time, (result,)))
        elif name == "gms":
            figures.add((CAPTIONS[5], "fit_gms.png", plot_dynamic_fit, (result,)))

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
            ready=ready,
        )
        stage = ident.stage(args.model)
    steps.note("figures and report")
    est = ident.estimate
    # the last results' figures together, the largest first: drawn in parallel
    last = []
    if ident.validations:
        last.append((CAPTIONS[6], "validation.png", plot_validation, (ident.validations,)))
    last.append((CAPTIONS[1], "stribeck.png", plot_stribeck, (est, ident.fits)))
    if "lugre" in ident.fits:
        last.append((CAPTIONS[4], "fit_lugre.png", plot_dynamic_fit, (ident.fits["lugre"],)))
    figures.add(*last)
    warnings = [command_signal_warning(args, log), friction_against_weight(ident.idim)]
    # imported while the last figures are drawn, not before the fits
    from .._version import __version__
    from ..identify.report import write_identification_report
    from ..io import atomic_write_text, staged_directory

    with staged_directory(args.out) as out:
        atomic_write_text(out / "identification.json", ident.to_json())
        stage.to_toml(out / "stage.toml")
        est.config.to_toml(out / "observer.toml")
        drawn = figures.write(out, CAPTIONS)
        write_identification_report(
            out / "report.html",
            ident,
            drawn,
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
    names = ", ".join(path.name for path in drawn.values())
    print(
        f"wrote {args.out}/: identification.json, stage.toml ({args.model} model), "
        f"observer.toml, report.html and {len(drawn)} figures ({names})"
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
