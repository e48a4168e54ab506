"""Run a sweep on an executor, batch by batch, resumably, and publish its folder.

:func:`run_sweep` submits the batches not yet on disk (:mod:`.store`) to a
:class:`concurrent.futures.Executor` (a Dask client's executor by default: a LocalCluster
here, or ``dask_executor(scheduler)`` on a cluster), writes each batch's Parquet file as it
returns, and when all are in publishes ``out``: ``runs.parquet``, ``summary.json``, the
figures, ``report.html``, ``sweep.json`` and ``batches/``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from concurrent.futures import Executor, as_completed
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..._signals import deferred
from ..._version import __version__
from ...io import atomic_write_bytes, atomic_write_text, staged_directory
from ...report.html import Figure, write_page
from . import analysis, figures, runner
from .interactive import runs_plot
from .section import sweep_section
from .spec import SweepSpec
from .store import BatchStore, parquet_bytes

TITLE = "nanostage robustness sweep"


@dataclass
class SweepResult:
    """A finished sweep.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    table : pyarrow.Table
        Every run (``runs.parquet``).
    summary : dict
        ``summary.json``.
    wall_time_s : float
        Time of this call (s), resumed batches not included.
    batches_run : int
        Batches run by this call (the others were on disk).
    batch_stats : list of BatchResult
        The batches run by this call, rows dropped (their times and workers).
    """

    spec: SweepSpec
    table: Any
    summary: dict[str, Any]
    wall_time_s: float = 0.0
    batches_run: int = 0
    batch_stats: list = field(default_factory=list)


class BatchesFailedError(RuntimeError):
    """Some batches raised (e.g. their worker was lost more often than Dask retries);
    the others are on disk and a second run of the same command retries these."""


def run_sweep(
    spec: SweepSpec,
    out: Path,
    *,
    executor: Executor | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    publish: bool = True,
) -> SweepResult:
    """Run ``spec`` into ``out``: the missing batches on ``executor``, then publish.

    Parameters
    ----------
    spec : SweepSpec
        The sweep (:func:`~.spec.load`).
    out : pathlib.Path
        The output folder (see :mod:`.store` for the partial folder beside it).
    executor : concurrent.futures.Executor, optional
        Where the batches run; if omitted, a Dask client of ``scheduler``, or of a
        LocalCluster of ``workers`` processes (:func:`nanostage.parallel.dask_executor`),
        made only when some batch is left to run.
    workers : int, optional
        Processes of that local cluster (the CPU count if omitted).
    scheduler : str, optional
        Address of a Dask scheduler to run on instead (``tcp://HOST:8786``).
    progress : callable, optional
        Called as ``progress(runs_done, runs_total)`` once at the start (the runs found on
        disk) and after every batch.
    publish : bool
        Write the figures, summary and report and publish ``out`` (default); False
        leaves the batches in the partial folder (benchmarks).

    Returns
    -------
    SweepResult
        The table, the summary and how the batches ran.

    Raises
    ------
    BatchesFailedError
        If some batches raised; nothing is published, finished batches stay on disk.
    """
    from ...parallel import dask_executor

    t0 = time.perf_counter()
    store = BatchStore(out, spec)
    store.open()
    stats: list[runner.BatchResult] = []
    try:
        todo = [b for b in range(spec.batches) if b not in store.finished()]
        done_runs = (
            spec.total_runs
            - sum(len(runner.batch_plants(spec, b)) for b in todo) * spec.runs_per_plant
        )
        if progress is not None:
            progress(done_runs, spec.total_runs)
        if todo:
            context = (
                nullcontext(executor) if executor is not None else dask_executor(scheduler, workers)
            )
            with context as ex:
                stats = _run_batches(ex, spec, todo, store, done_runs, progress)
        table = store.assemble()
    except BaseException:
        store.close()
        raise
    summary = analysis.summarize(table, spec)
    result = SweepResult(spec, table, summary, time.perf_counter() - t0, len(stats), stats)
    if publish:
        save(result, out, store)
        store.remove()
    else:
        store.close()
    return result


def _run_batches(
    ex: Executor, spec: SweepSpec, todo: list[int], store: BatchStore, done_runs: int, progress
):
    # the pool may start processes while tasks are submitted: no signal may land in a fork
    with deferred():
        futures = {ex.submit(runner.run_batch, spec, b): b for b in todo}
    stats = []
    failed: list[tuple[int, BaseException]] = []
    try:
        for future in as_completed(futures):
            b = futures[future]
            try:
                res = future.result()
            except Exception as exc:  # reported once the others are in
                failed.append((b, exc))
                continue
            store.write(res)
            done_runs += len(res.rows["run"])
            stats.append(
                runner.BatchResult(
                    res.batch,
                    {},
                    res.wall_s,
                    res.worker,
                    res.first_in_process,
                    res.compiled,
                    res.timings,
                )
            )
            if progress is not None:
                progress(done_runs, spec.total_runs)
    except BaseException:
        for future in futures:
            future.cancel()
        raise
    if failed:
        b, exc = failed[0]
        raise BatchesFailedError(
            f"{len(failed)} of {len(todo)} batches failed "
            f"(batch {b}: {type(exc).__name__}: {exc}); "
            "the others are saved: run the same command again to retry these"
        )
    return stats


def save(result: SweepResult, out: Path, store: BatchStore) -> Path:
    """Publish the sweep's folder (whole or not at all).

    Parameters
    ----------
    result : SweepResult
        The finished sweep.
    out : pathlib.Path
        The output folder.
    store : BatchStore
        Its batches (linked into ``out/batches``).

    Returns
    -------
    pathlib.Path
        ``out``.
    """
    spec = result.spec
    meta = {"wall_time_s": result.wall_time_s, "batches_run": result.batches_run}
    with staged_directory(out, meta=meta) as staged:
        atomic_write_bytes(staged / "runs.parquet", parquet_bytes(result.table))
        atomic_write_text(staged / "summary.json", json.dumps(result.summary, indent=2) + "\n")
        figs = draw(result, staged)
        plot = runs_plot(spec, result.table)
        section = sweep_section(spec, result.summary, figs, () if plot is None else (plot,))
        write_page(staged / "report.html", TITLE, [section], meta=f"nanostage {__version__}")
        store.link_batches(staged)
    return Path(out)


def draw(result: SweepResult, folder: Path) -> tuple[Figure, ...]:
    """Write the figures into ``folder`` (re-running the worst cases for their traces).

    Parameters
    ----------
    result : SweepResult
        The finished sweep.
    folder : pathlib.Path
        Where the PNGs go.

    Returns
    -------
    tuple of Figure
        The figures for the report.
    """
    spec, table, summary = result.spec, result.table, result.summary
    comps, trajs = list(spec.compensators), [t.name for t in spec.trajectories]
    out = [
        Figure(
            "nrmse_distribution",
            figures.plot_distributions(
                table, summary, comps, trajs, folder / "nrmse_distribution.png"
            ),
            "empirical CDF of the NRMSE of each compensator's stable runs (unstable runs keep the "
            "curve below 1); dotted lines: p95",
        )
    ]
    if spec.worst_cases:
        worst = analysis.worst_runs(table, spec, spec.worst_cases)
        names = [n for n, _ in spec.uncertain]
        traces = {}
        for c, runs in worst.items():
            traces[c] = []
            for r in runs:
                row = table.slice(r, 1).to_pylist()[0]
                label = ", ".join(f"{n} {row[n]:.4g}" for n in names)
                nrmse = row["nrmse_percent"]
                label += (
                    f"; NRMSE {nrmse:.3g} %"
                    if row["stable"]
                    else f"; {row['reason'] or 'unstable'}"
                )
                res, start = runner.rerun(spec, r)
                traces[c].append((r, label, res, start))
        out.append(
            Figure(
                "worst_cases",
                figures.plot_worst(traces, folder / "worst_cases.png"),
                f"tracking error of the {spec.worst_cases} worst runs of each compensator "
                "(unstable first, then the highest NRMSE), re-simulated from their seeds",
            )
        )
    if spec.uncertain:
        out.append(
            Figure(
                "sensitivity",
                figures.plot_sensitivity(
                    summary,
                    [n for n, _ in spec.uncertain],
                    comps,
                    trajs,
                    folder / "sensitivity.png",
                ),
                "Spearman rank correlation of the NRMSE with each uncertain parameter, per "
                "compensator, over the stable runs (0: no monotonic dependence)",
            )
        )
    return tuple(out)
