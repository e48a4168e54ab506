"""Tune the observer's Q, R and adaptive-R law on a set of reference trajectories (and,
with ``compensator``, any tunable compensator kind's design: :mod:`.kinds`).

The founding paper tuned Q and R "to minimize the NRMSE over a wide spectrum of reference
trajectories". ``tune`` does that with scipy's Nelder-Mead in log-scaled coordinates,
starting from the paper's values.

Only the ratios ``Q_i / R`` set the Kalman gain (scaling Q and R together changes
nothing), so R is held at its starting value and the four ``Q_i`` are searched; with the
linear move in the set, the velocity-scaled R law's ``reference_velocity`` (log-scaled) and
``exponent`` are searched too.

The objective is the geometric mean of the NRMSE over the runs (the mean of
``log10 NRMSE``): the sines' NRMSE is four orders of magnitude above the linear move's,
and an arithmetic mean would ignore the move. An unstable candidate scores a fixed
penalty and is recorded as skipped. Before any run, each candidate's loop is analysed
(:mod:`.bounds`): one with peak ``|S|`` above 2 or a disk margin below 0.5 on the nominal
stage is rejected unsimulated, scored the penalty plus its violation.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from pathlib import Path

import numpy as np

from ... import _validate as check
from ...compensators import ObserverConfig, VelocityScaledR
from ...compensators.space import EXPONENT_BOUNDS, Q_DECADES, VREF_BOUNDS
from ...parallel import can_fork, parallel_map, worker_count
from ...stage import Stage
from ..controllers import Controller
from ..paper import data as paper
from ..paper.runs import RunSpec, run_one
from .bounds import MAX_PEAK_SENSITIVITY, MIN_DISK_MARGIN, check_candidate
from .result import UNSTABLE_PENALTY, Evaluation, TuneResult
from .simplex import nelder_mead

__all__ = ["UNSTABLE_PENALTY", "Evaluation", "TuneResult", "tune", "tuning_runs"]

TRAJECTORY_SETS = ("sine-grid", "linear")
# the search box, Q_DECADES around the starting Q and the adaptive law's VREF_BOUNDS and
# EXPONENT_BOUNDS, is the Kalman kinds' search space (nanostage.compensators.space)


def tuning_runs(trajectories: Sequence[str]) -> list[RunSpec]:
    """The runs scored for each candidate.

    Parameters
    ----------
    trajectories : sequence of str
        Subset of ``("sine-grid", "linear")``.

    Returns
    -------
    list of RunSpec
        The 12 sines of the paper's grid with the observer (constant R) and/or the
        linear move with the adaptive R.
    """
    runs: list[RunSpec] = []
    if "sine-grid" in trajectories:
        runs += [
            RunSpec("sine", Controller.PID_KF, f, a)
            for f in paper.SINE_FREQUENCIES_HZ
            for a in paper.SINE_AMPLITUDES_M
        ]
    if "linear" in trajectories:
        runs.append(RunSpec("linear", Controller.PID_KF_ADAPTIVE, 0.0, paper.LINEAR_DISTANCE_M))
    return runs


def _decode(u: np.ndarray, start: ObserverConfig, adaptive: bool) -> ObserverConfig:
    q = tuple(
        float(q0 * 10.0 ** np.clip(ui, -Q_DECADES, Q_DECADES))
        for q0, ui in zip(start.Q, u[:4], strict=True)
    )
    schedule = start.r_schedule
    if adaptive:
        v_ref = float(np.clip(10.0 ** u[4], *VREF_BOUNDS))
        exponent = float(np.clip(u[5], *EXPONENT_BOUNDS))
        max_factor = schedule.max_factor if isinstance(schedule, VelocityScaledR) else 1e4
        schedule = VelocityScaledR(v_ref, exponent, max_factor)
    return ObserverConfig(Q=q, R=start.R, r_schedule=schedule)


def _at_bounds(config: ObserverConfig, start: ObserverConfig) -> list[str]:
    """Parameters of ``config`` on the edge of the search box (the optimum may lie beyond)."""
    names = []
    for name, q, q0 in zip(("Q_x", "Q_v", "Q_F", "Q_dF"), config.Q, start.Q, strict=True):
        if q0 > 0 and abs(abs(math.log10(q / q0)) - Q_DECADES) < 1e-9:
            names.append(name)
    sched = config.r_schedule
    if isinstance(sched, VelocityScaledR) and isinstance(start.r_schedule, VelocityScaledR):
        for name, value, bounds in (
            ("reference_velocity", sched.reference_velocity, VREF_BOUNDS),
            ("exponent", sched.exponent, EXPONENT_BOUNDS),
        ):
            if any(abs(value - b) <= 1e-9 * abs(b) for b in bounds):
                names.append(name)
    return names


def _score(args: tuple) -> tuple[float, bool]:
    spec, stage, plant, bandwidth_hz, config, seed = args
    out = run_one(spec, stage, plant, bandwidth_hz, config, config, seed)
    if not out.stable or not math.isfinite(out.nrmse_percent) or out.nrmse_percent <= 0:
        return UNSTABLE_PENALTY, False
    return math.log10(out.nrmse_percent), True


def tune(
    stage: Stage | None = None,
    *,
    compensator: str = "kalman",
    plant: Stage | None = None,
    trajectories: Sequence[str] = TRAJECTORY_SETS,
    budget: int = 40,
    seed: int = 0,
    start: ObserverConfig | None = None,
    bandwidth_hz: float = paper.DEFAULT_BANDWIDTH_HZ,
    workers: int | None = None,
    executor: Executor | None = None,
    progress: Callable[[Evaluation], None] | None = None,
    out: Path | None = None,
) -> TuneResult:
    """Search Q (and the adaptive-R law), or a compensator kind's design parameters, to
    minimise the NRMSE over the trajectories.

    Parameters
    ----------
    stage : Stage, optional
        The nominal stage the PID and the observers are designed on;
        ``Stage.default()`` if omitted.
    compensator : str
        What is tuned: ``"kalman"`` (default) the paper's observer pair as described in
        the module docstring; any other kind of
        :func:`~nanostage.compensators.space.tunable_kinds` its own search space, every
        run with that compensator (:func:`.kinds.tune_kind`).
    plant : Stage, optional
        The stage simulated; ``stage`` if omitted.
    trajectories : sequence of str
        Non-empty subset of ``("sine-grid", "linear")``.
    budget : int
        Number of candidate evaluations, 1 to 10000 (each simulates every run).
    seed : int
        Noise seed of the simulations (the search itself is deterministic).
    start : ObserverConfig, optional
        Starting point of the ``"kalman"`` search (the other kinds start from their
        default design); the paper's tuning (with the velocity-scaled R when the linear
        move is in the set) if omitted. The search box lies around it; a start the loop
        analysis rejects is moved inside first (``Q_F`` lowered by whole decades).
    bandwidth_hz : float
        PID crossover (Hz) of the fixed PID.
    workers : int, optional
        Processes for the runs of one candidate (one forked pool for the whole search);
        the CPU count if omitted.
    executor : concurrent.futures.Executor, optional
        Run the candidates' runs there instead.
    progress : callable, optional
        Called with each :class:`Evaluation`.
    out : pathlib.Path, optional
        Also write ``observer.toml``, ``tune.json`` and ``convergence.png`` there
        (:meth:`TuneResult.save`, all or nothing).

    Returns
    -------
    TuneResult
        The best stable candidate, the history and the comparison with the start.
    """
    stage = Stage.default() if stage is None else stage
    plant = stage if plant is None else plant
    trajectories = tuple(trajectories)
    if not trajectories or any(t not in TRAJECTORY_SETS for t in trajectories):
        raise ValueError(
            f"trajectories must be a non-empty subset of {', '.join(TRAJECTORY_SETS)}, "
            f"got {', '.join(trajectories) or 'nothing'}"
        )
    budget = check.integer("budget", budget, 1, 10_000)
    seed = check.integer("seed", seed, 0, 2**32 - 1)
    if compensator != "kalman":
        from .kinds import tune_kind

        if start is not None:
            raise ValueError(f"start applies to compensator 'kalman' only, got {compensator!r}")
        return tune_kind(
            compensator,
            stage,
            plant=plant,
            trajectories=trajectories,
            budget=budget,
            seed=seed,
            bandwidth_hz=bandwidth_hz,
            workers=workers,
            executor=executor,
            progress=progress,
            out=out,
        )
    adaptive = "linear" in trajectories
    if start is None:
        start = ObserverConfig.paper(adaptive=adaptive)
    elif adaptive and not isinstance(start.r_schedule, VelocityScaledR):
        start = ObserverConfig(start.Q, start.R, ObserverConfig.paper(True).r_schedule)
    runs = tuning_runs(trajectories)
    n_workers = worker_count(workers)
    u0 = np.zeros(6 if adaptive else 4)
    if adaptive:
        u0[4] = math.log10(start.r_schedule.reference_velocity)
        u0[5] = start.r_schedule.exponent
    # a start outside the analysis bounds (the paper's observer beside a PID kept slow by
    # a structural mode) is moved inside first: Q_F lowered decade by decade, an observer
    # 10^(1/6) slower each, analysis only (the box stays around the start)
    moved = 0
    for k in range(int(Q_DECADES) + 1):
        trial = u0.copy()
        trial[2] -= k
        if check_candidate(stage, bandwidth_hz, _decode(trial, start, adaptive)).admissible:
            u0, moved = trial, k
            break
    history: list[Evaluation] = []

    def objective(u: np.ndarray, pool: Executor | None) -> float:
        if len(history) >= budget:
            return history[-1].objective if history else UNSTABLE_PENALTY
        config = _decode(u, start, adaptive)
        verdict = check_candidate(stage, bandwidth_hz, config)
        if not verdict.admissible:
            value = UNSTABLE_PENALTY + verdict.violation
            ev = Evaluation(len(history), config, value, 10.0**value, False, verdict.reason)
            history.append(ev)
            if progress is not None:
                progress(ev)
            return value
        jobs = [(spec, stage, plant, bandwidth_hz, config, seed) for spec in runs]
        scores = parallel_map(_score, jobs, executor=pool, workers=1)
        stable = all(ok for _, ok in scores)
        value = float(np.mean([s for s, _ in scores])) if stable else UNSTABLE_PENALTY
        ev = Evaluation(len(history), config, value, 10.0**value, stable)
        history.append(ev)
        if progress is not None:
            progress(ev)
        return value

    t0 = time.perf_counter()
    local = executor is None and n_workers > 1 and len(runs) > 1 and can_fork()
    if local:
        run_one(runs[-1], stage, plant, bandwidth_hz, start, start, seed)  # compile before forking
    nelder_mead(
        objective,
        u0,
        [1.0 if i < 4 else 0.5 for i in range(u0.size)],
        budget,
        executor,
        n_workers if local else 1,
    )
    best = min([e for e in history if e.stable] or history, key=lambda e: e.objective)
    # the start as evaluated (moved inside the analysis bounds if it had to be); the
    # search box stays around the given start
    box_start, start = start, history[0].config if history else start
    extra = {
        "start_bandwidth_hz": start.build(
            stage.mass, stage.force_constant, stage.control_period
        ).bandwidth_hz(),
        "best_bandwidth_hz": best.config.build(
            stage.mass, stage.force_constant, stage.control_period
        ).bandwidth_hz(),
        "skipped_unstable": sum(not e.stable for e in history),
        "rejected_by_analysis": sum(bool(e.rejected) for e in history),
        "start_q_f_lowered_decades": moved,
        "analysis_bounds": {
            "max_peak_sensitivity": MAX_PEAK_SENSITIVITY,
            "min_disk_margin": MIN_DISK_MARGIN,
        },
        "at_search_bound": _at_bounds(best.config, box_start),
    }
    result = TuneResult(
        best=best.config,
        start=start,
        history=history,
        trajectories=trajectories,
        bandwidth_hz=bandwidth_hz,
        wall_time_s=time.perf_counter() - t0,
        budget=budget,
        seed=seed,
        extra=extra,
    )
    return result.publish(out)
