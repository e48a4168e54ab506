"""``nanostage sweep``: Monte Carlo and grid sweeps over the plant's uncertain parameters."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from concurrent.futures import Executor
from contextlib import contextmanager
from pathlib import Path

from ._common import UsageError, existing_file, number, out_dir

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
    for name, s in result.summary["compensators"].items():

        def f(x):
            return "-" if x is None else f"{x:.4g}"

        print(
            f"{name:<18} {s['runs']:>7} {100 * s['unstable_fraction']:>8.2f}% "
            f"{f(s['p50_nrmse_percent']):>9} {f(s['p95_nrmse_percent']):>9} "
            f"{f(s['p99_nrmse_percent']):>9} {f(s['max_nrmse_percent']):>9}"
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
    sw = sub.add_parser(
        "sweep", help="Monte Carlo / grid sweep over uncertain plant parameters (Dask)"
    )
    sw.add_argument(
        "spec", type=existing_file, metavar="SPEC.toml", help="the sweep (docs/sweeps.md)"
    )
    sw.add_argument(
        "--out",
        type=out_dir,
        default=Path("sweep-output"),
        help="output folder (default sweep-output); a killed sweep resumes into it",
    )
    add_scheduler_option(sw)
    sw.add_argument(
        "--workers",
        type=number(1, 64, integer=True),
        default=None,
        help="worker processes of the local Dask cluster (default: the CPU count); "
        "ignored with --scheduler",
    )
    sw.set_defaults(func=_cmd_sweep)
