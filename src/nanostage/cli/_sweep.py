"""``nanostage sweep``: Monte Carlo and grid sweeps over the plant's uncertain parameters.

Writes ``runs.parquet`` (one row per plant, compensator and trajectory), ``summary.json``
(NRMSE percentiles, unstable fractions, sensitivities), ``report.html`` and figures; a
killed sweep resumes from the batches already on disk.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from concurrent.futures import Executor
from contextlib import contextmanager

from ._common import UsageError, add_command, add_out, existing_file, number

_MISSING = (
    "nanostage sweep needs dask.distributed, pyarrow and tqdm: pip install 'nanostage[sweep]'"
)


def _need_dependencies() -> None:
    try:
        import distributed  # noqa: F401
        import pyarrow  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        raise UsageError(_MISSING) from None


@contextmanager
def scheduler_executor(address: str | None) -> Iterator[Executor | None]:
    """The executor of ``--scheduler ADDRESS`` (a Dask client's), or None without it
    (the command's own local processes).

    Parameters
    ----------
    address : str or None
        The option's value.

    Yields
    ------
    concurrent.futures.Executor or None
        Where the command runs its simulations.
    """
    if address is None:
        yield None
        return
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise UsageError(
            "--scheduler needs dask.distributed: pip install 'nanostage[sweep]'"
        ) from None
    from ..parallel import dask_executor

    with dask_executor(address) as executor:
        yield executor


def _cmd_sweep(args: argparse.Namespace) -> int:
    _need_dependencies()
    from tqdm import tqdm

    from ..studies.sweep import BatchesFailedError, load, partial_dir, run_sweep

    spec = load(args.spec)
    bars: list = []

    def progress(done: int, total: int) -> None:
        if not bars:  # the runs found on disk are the start, not part of the rate
            bars.append(
                tqdm(
                    total=total,
                    initial=done,
                    unit="run",
                    desc="sweep",
                    disable=not sys.stderr.isatty(),
                    dynamic_ncols=True,
                    smoothing=0.1,
                )
            )
            return
        bars[0].update(done - bars[0].n)

    try:
        result = run_sweep(
            spec, args.out, workers=args.workers, scheduler=args.scheduler, progress=progress
        )
    except BatchesFailedError as exc:
        for bar in bars:
            bar.close()
        print(f"nanostage: error: {exc} (kept in {partial_dir(args.out)})", file=sys.stderr)
        return 1
    finally:
        for bar in bars:
            bar.close()
    print(
        f"{'compensator':<18} {'runs':>7} {'unstable':>9} "
        f"{'p50 %':>9} {'p95 %':>9} {'p99 %':>9} {'max %':>9}"
    )

    def f(x):
        return "-" if x is None else f"{x:.4g}"

    for name, s in result.summary["compensators"].items():
        print(
            f"{name:<18} {s['runs']:>7} {100 * s['unstable_fraction']:>8.2f}% "
            f"{f(s['p50_nrmse_percent']):>9} {f(s['p95_nrmse_percent']):>9} "
            f"{f(s['p99_nrmse_percent']):>9} {f(s['max_nrmse_percent']):>9}"
        )
    if "margins" in result.summary:
        print(f"{'loop margins':<18} {'plants':>7} {'unstable':>9} {'min disk':>9} {'p5 disk':>9}")
        for name, m in result.summary["margins"].items():
            frac = m["linear_unstable_fraction"]
            print(
                f"{name:<18} {m['plants']:>7} "
                f"{'-' if frac is None else f'{100 * frac:.2f}%':>9} "
                f"{f(m['min_disk_margin']):>9} {f(m['p5_disk_margin']):>9}"
            )
    resumed = spec.batches - result.batches_run
    print(
        f"wrote {args.out}/runs.parquet, summary.json, report.html and figures "
        f"({spec.total_runs} runs in {spec.batches} batches, {resumed} found on disk, "
        f"{result.wall_time_s:.1f} s)"
    )
    return 0


def scheduler_address(text: str) -> str:
    """An argparse type: a Dask scheduler address (``tcp://HOST:PORT``, ``HOST:PORT``)."""
    text = text.strip()
    if not text or any(c.isspace() for c in text):
        raise argparse.ArgumentTypeError(
            f"must be a scheduler address such as tcp://HOST:8786, got {text!r}"
        )
    return text


def add_scheduler_option(parser) -> None:
    """The ``--scheduler`` option shared by sweep, reproduce and tune.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument(
        "--scheduler",
        type=scheduler_address,
        default=None,
        metavar="ADDRESS",
        help="run on the Dask scheduler at ADDRESS (tcp://HOST:8786); default: on this machine",
    )


def add_parser(sub) -> None:
    """Register ``nanostage sweep`` on the subparsers ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommand registry of the main parser.
    """
    sw = add_command(
        sub,
        "sweep",
        help="Monte Carlo / grid sweep over uncertain plant parameters (Dask)",
        description=(
            "Draws plants around the nominal stage of SPEC.toml (random spreads and grids of\n"
            "its parameters, docs/sweeps.md) and runs every compensator on every trajectory on\n"
            "each, the controllers designed on the nominal stage only, on a local Dask\n"
            "cluster or a --scheduler. Writes runs.parquet (NRMSE, stability, reason per run),\n"
            "summary.json (NRMSE percentiles, unstable fraction, Spearman sensitivities),\n"
            "report.html with the worst cases' traces, and figures. Run again with the same\n"
            "--out, a killed sweep resumes from the batches on disk."
        ),
        examples=[
            "nanostage sweep examples/09_sweep.toml          # ./sweep-output, all CPUs",
            "nanostage sweep my_sweep.toml --workers 2 --out robustness",
            "nanostage sweep my_sweep.toml --scheduler tcp://10.0.0.5:8786",
        ],
    )
    sw.add_argument(
        "spec",
        type=existing_file,
        metavar="SPEC.toml",
        help="the sweep: nominal stage or preset, compensators, trajectories, spreads "
        "(docs/sweeps.md)",
    )
    add_out(
        sw,
        "sweep-output",
        "runs.parquet, summary.json, report.html and the figures (a killed sweep resumes into it)",
    )
    add_scheduler_option(sw)
    sw.add_argument(
        "--workers",
        type=number(1, 64, integer=True),
        default=None,
        help="worker processes of the local Dask cluster, 1 to 64 (default: the CPU count); "
        "ignored with --scheduler",
    )
    sw.set_defaults(func=_cmd_sweep)
