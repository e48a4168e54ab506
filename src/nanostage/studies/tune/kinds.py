"""Tune any compensator kind's own design on the paper's trajectories.

Each tunable kind declares its search space in the compensators package
(:mod:`nanostage.compensators.space`: the Kalman kinds their Q and R law, the DOB its
bandwidth and Q-filter order, the ESO its bandwidth). The search is the one of
:mod:`.search`: scipy's Nelder-Mead from the kind's default design (the start, ``u = 0``;
log parameters in decades), the objective the geometric-mean NRMSE over the runs, every
run with the candidate compensator beside the fixed PID, both designed on the nominal
stage. A candidate decoded to the values of an earlier one (clipped to the box, an
integer rounded) is not simulated again. A candidate whose design fails (a bandwidth the
design cannot reach) scores the unstable penalty; one of a kind with a linear form
(:func:`nanostage.analysis.linear_kinds`) is analysed first and rejected unsimulated
outside the loop-margin bounds of :mod:`.bounds`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from pathlib import Path

import numpy as np

from ...analysis import linear_kinds
from ...analysis.controllers import observer_bandwidth_hz
from ...compensators import (
    Compensator,
    CompensatorConfig,
    KalmanFrictionObserver,
    ObserverConfig,
    registered,
)
from ...compensators.space import SearchSpace, search_space
from ...control import PID
from ...parallel import can_fork, parallel_map, worker_count
from ...stage import Stage
from ..paper import data as paper
from ..paper.runs import RunSpec, run_with
from .bounds import MAX_PEAK_SENSITIVITY, MIN_DISK_MARGIN, check_compensator
from .result import UNSTABLE_PENALTY, Evaluation, TuneResult
from .simplex import nelder_mead


def kind_runs(trajectories: Sequence[str], kind: str) -> list[RunSpec]:
    """The runs scored for each candidate of ``kind``.

    Parameters
    ----------
    trajectories : sequence of str
        Subset of ``("sine-grid", "linear")``.
    kind : str
        The compensator kind (labels the runs).

    Returns
    -------
    list of RunSpec
        The 12 sines of the paper's grid and/or the linear move, with ``kind``.
    """
    runs: list[RunSpec] = []
    if "sine-grid" in trajectories:
        runs += [
            RunSpec("sine", kind, f, a)
            for f in paper.SINE_FREQUENCIES_HZ
            for a in paper.SINE_AMPLITUDES_M
        ]
    if "linear" in trajectories:
        runs.append(RunSpec("linear", kind, 0.0, paper.LINEAR_DISTANCE_M))
    return runs


def as_config(
    kind: str, values: Mapping[str, float], built: Compensator
) -> ObserverConfig | CompensatorConfig:
    """The file form of a candidate: ``observer.toml``'s for a Kalman kind.

    Parameters
    ----------
    kind : str
        The kind.
    values : mapping
        The search-space values.
    built : Compensator
        The compensator they design.

    Returns
    -------
    ObserverConfig or CompensatorConfig
        What :func:`nanostage.compensators.design_for` turns back into ``built``.
    """
    if isinstance(built, KalmanFrictionObserver):
        return ObserverConfig(tuple(float(q) for q in np.diag(built.Q)), built.R, built.r_schedule)
    return CompensatorConfig(kind, dict(values))


def _score(args: tuple) -> tuple[float, bool]:
    spec, stage, plant, pid, compensator, seed = args
    out = run_with(spec, stage, plant, pid, compensator, seed)
    if not out.stable or not math.isfinite(out.nrmse_percent) or out.nrmse_percent <= 0:
        return UNSTABLE_PENALTY, False
    return math.log10(out.nrmse_percent), True


def tune_kind(
    kind: str,
    stage: Stage,
    *,
    plant: Stage | None,
    trajectories: tuple[str, ...],
    budget: int,
    seed: int,
    bandwidth_hz: float,
    workers: int | None = None,
    executor: Executor | None = None,
    progress: Callable[[Evaluation], None] | None = None,
    out: Path | None = None,
) -> TuneResult:
    """Search ``kind``'s design parameters (arguments validated by :func:`.search.tune`).

    Parameters
    ----------
    kind : str
        One of :func:`~nanostage.compensators.space.tunable_kinds` but ``"kalman"``.
    stage, plant, trajectories, budget, seed, bandwidth_hz, workers, executor, progress, out
        As :func:`.search.tune`.

    Returns
    -------
    TuneResult
        With :attr:`~TuneResult.space` set; ``best`` an :class:`ObserverConfig` for a
        Kalman kind, a :class:`CompensatorConfig` otherwise.
    """
    plant = stage if plant is None else plant
    space: SearchSpace = search_space(kind, stage)
    pid = PID.for_stage(stage, bandwidth_hz)
    runs = kind_runs(trajectories, kind)
    bounded = kind in linear_kinds()
    history: list[Evaluation] = []
    n_workers = worker_count(workers)

    def record(ev: Evaluation) -> float:
        history.append(ev)
        if progress is not None:
            progress(ev)
        return ev.objective

    seen: dict[tuple[float, ...], float] = {}

    def objective(u: np.ndarray, pool: Executor | None) -> float:
        if len(history) >= budget:
            return history[-1].objective if history else UNSTABLE_PENALTY
        values = space.decode(u)
        # a point clipped to the box (or rounded to an integer) again, to 10 digits (the
        # other coordinates then differ in their last bits): its known score, neither
        # simulated nor counted (scipy's maxfev still counts the call)
        key = tuple(float(f"{v:.10g}") for v in values.values())
        if key in seen:
            return seen[key]
        seen[key] = value = _evaluate(values, pool)
        return value

    def _evaluate(values: dict[str, float], pool: Executor | None) -> float:
        try:
            built = space.build(values)
        except ValueError as exc:  # the design cannot reach these values
            kalman = issubclass(registered()[kind], KalmanFrictionObserver)
            config = None if kalman else CompensatorConfig(kind, values)
            value = UNSTABLE_PENALTY + 1.0
            ev = Evaluation(len(history), config, value, 10.0**value, False, str(exc), values)
            return record(ev)
        config = as_config(kind, values, built)
        if bounded:
            verdict = check_compensator(stage, bandwidth_hz, built)
            if not verdict.admissible:
                value = UNSTABLE_PENALTY + verdict.violation
                ev = Evaluation(
                    len(history), config, value, 10.0**value, False, verdict.reason, values
                )
                return record(ev)
        jobs = [(spec, stage, plant, pid, built, seed) for spec in runs]
        scores = parallel_map(_score, jobs, executor=pool, workers=1)
        stable = all(ok for _, ok in scores)
        value = float(np.mean([s for s, _ in scores])) if stable else UNSTABLE_PENALTY
        return record(Evaluation(len(history), config, value, 10.0**value, stable, "", values))

    t0 = time.perf_counter()
    u0 = np.zeros(len(space.parameters))
    local = executor is None and n_workers > 1 and len(runs) > 1 and can_fork()
    if local:  # compile before forking
        run_with(runs[-1], stage, plant, pid, space.build(space.decode(u0)), seed)
    nelder_mead(objective, u0, space.steps, budget, executor, n_workers if local else 1)
    best = min([e for e in history if e.stable] or history, key=lambda e: e.objective)
    start = history[0]

    def bandwidth(ev: Evaluation) -> float | None:
        try:
            return observer_bandwidth_hz(space.build(ev.parameters))
        except ValueError:
            return None

    extra = {
        "start_bandwidth_hz": bandwidth(start),
        "best_bandwidth_hz": bandwidth(best),
        "bandwidth_definition": (
            "-3 dB of force disturbance to estimate (nanostage.compensators.bandwidth)"
            if kind in ("dob", "eso")
            else "largest pole of the stationary filter (KalmanFrictionObserver.bandwidth_hz)"
        ),
        "skipped_unstable": sum(not e.stable for e in history),
        "rejected_by_analysis": sum(bool(e.rejected) for e in history),
        "analysis_bounds": (
            {"max_peak_sensitivity": MAX_PEAK_SENSITIVITY, "min_disk_margin": MIN_DISK_MARGIN}
            if bounded
            else None
        ),
        "search_space": [
            {"parameter": p.name, "unit": p.unit, "low": p.low, "high": p.high, "log": p.log}
            for p in space.parameters
        ],
        "at_search_bound": space.at_bounds(best.parameters),
    }
    result = TuneResult(
        best=best.config,
        start=start.config,
        history=history,
        trajectories=trajectories,
        bandwidth_hz=bandwidth_hz,
        wall_time_s=time.perf_counter() - t0,
        budget=budget,
        seed=seed,
        extra=extra,
        compensator=kind,
        space=space,
    )
    return result.publish(out)
