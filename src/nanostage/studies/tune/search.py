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

import json
import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ... import _validate as check
from ..._version import __version__
from ...compensators import CompensatorConfig, ObserverConfig, VelocityScaledR
from ...compensators.space import SearchSpace
from ...io import atomic_write_text, staged_directory
from ...parallel import can_fork, parallel_map, process_pool, worker_count
from ...report.html import Figure, Section, escape, table
from ...stage import Stage
from ..controllers import Controller
from ..paper import data as paper
from ..paper.runs import RunSpec, run_one
from .bounds import MAX_PEAK_SENSITIVITY, MIN_DISK_MARGIN, check_candidate

TRAJECTORY_SETS = ("sine-grid", "linear")
#: objective of an unstable candidate (log10 of 1000 % NRMSE)
UNSTABLE_PENALTY = 3.0
#: search box, decades around the starting Q, and for the adaptive law
Q_DECADES = 6.0
VREF_BOUNDS = (1e-7, 1e-2)  # m/s
EXPONENT_BOUNDS = (0.5, 4.0)


@dataclass(frozen=True)
class Evaluation:
    """One candidate of the search.

    Parameters
    ----------
    index : int
        Evaluation number, from 0.
    config : ObserverConfig
        The candidate.
    objective : float
        Mean ``log10`` NRMSE (or the penalty).
    mean_nrmse_percent : float
        Geometric-mean NRMSE (%), ``10**objective``.
    stable : bool
        Whether every run was stable (False for a candidate the analysis rejected).
    rejected : str
        Why the loop analysis rejected it, unsimulated ("" if it was admitted).
    parameters : dict
        The searched parameters' values (:mod:`nanostage.compensators.space`); empty for
        the paper's observer pair, whose values are ``config``'s.
    """

    index: int
    config: ObserverConfig | CompensatorConfig
    objective: float
    mean_nrmse_percent: float
    stable: bool
    rejected: str = ""
    parameters: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class TuneResult:
    """Outcome of :func:`tune`.

    Parameters
    ----------
    best : ObserverConfig or CompensatorConfig
        The best stable candidate (an :class:`ObserverConfig` for the Kalman kinds).
    start : ObserverConfig or CompensatorConfig
        Where the search started (the paper's tuning by default, with ``Q_F`` lowered
        where the loop analysis rejected it: ``extra["start_q_f_lowered_decades"]``).
    history : list of Evaluation
        Every evaluation in order.
    trajectories : tuple of str
        The trajectory sets tuned on.
    bandwidth_hz : float
        PID crossover used.
    wall_time_s : float
        Wall time of the search (s).
    budget : int
        Evaluations allowed.
    seed : int
        Noise seed of the simulations.
    extra : dict
        Observer bandwidths of ``start`` and ``best`` on the stage.
    compensator : str
        The kind tuned; ``"kalman"`` is the paper's observer pair (constant R on the
        sines, the velocity-scaled R on the linear move).
    space : SearchSpace, optional
        The kind's search space (None for the paper's pair).
    """

    best: ObserverConfig | CompensatorConfig
    start: ObserverConfig | CompensatorConfig
    history: list[Evaluation]
    trajectories: tuple[str, ...]
    bandwidth_hz: float
    wall_time_s: float
    budget: int = 0
    seed: int = 0
    extra: dict[str, Any] = field(default_factory=dict)
    compensator: str = "kalman"
    space: SearchSpace | None = field(default=None, repr=False, compare=False)

    @property
    def file_name(self) -> str:
        """``observer.toml`` for the Kalman kinds, ``compensator.toml`` otherwise."""
        return "observer.toml" if isinstance(self.best, ObserverConfig) else "compensator.toml"

    @property
    def best_evaluation(self) -> Evaluation:
        """The evaluation of :attr:`best`."""
        stable = [e for e in self.history if e.stable] or self.history
        return min(stable, key=lambda e: e.objective)

    @property
    def start_evaluation(self) -> Evaluation:
        """The first evaluation (the starting point)."""
        return self.history[0]

    def comparison(self) -> list[dict[str, Any]]:
        """Tuned against starting values, parameter by parameter.

        Returns
        -------
        list of dict
            ``parameter, unit, start, tuned``.
        """
        if self.space is not None:
            return self._space_comparison(self.space)
        names = ("Q_x", "Q_v", "Q_F", "Q_dF")
        units = ("m^2", "m^2/s^2", "N^2", "N^2/s^2")
        rows = [
            {"parameter": n, "unit": u, "start": a, "tuned": b}
            for n, u, a, b in zip(names, units, self.start.Q, self.best.Q, strict=True)
        ]
        rows.append({"parameter": "R", "unit": "m^2", "start": self.start.R, "tuned": self.best.R})
        for label, cfg in (("start", self.start), ("tuned", self.best)):
            sched = cfg.r_schedule
            if isinstance(sched, VelocityScaledR):
                for key in ("reference_velocity", "exponent"):
                    row = next((r for r in rows if r["parameter"] == key), None)
                    if row is None:
                        row = {
                            "parameter": key,
                            "unit": "m/s" if key[0] == "r" else "",
                            "start": None,
                            "tuned": None,
                        }
                        rows.append(row)
                    row[label] = getattr(sched, key)
        rows.append(
            {
                "parameter": "geometric-mean NRMSE",
                "unit": "%",
                "start": self.start_evaluation.mean_nrmse_percent,
                "tuned": self.best_evaluation.mean_nrmse_percent,
            }
        )
        rows.append(
            {
                "parameter": "observer bandwidth",
                "unit": "Hz",
                "start": self.extra.get("start_bandwidth_hz"),
                "tuned": self.extra.get("best_bandwidth_hz"),
            }
        )
        return rows

    def _space_comparison(self, space: SearchSpace) -> list[dict[str, Any]]:
        start, best = self.start_evaluation.parameters, self.best_evaluation.parameters
        rows = [
            {"parameter": p.name, "unit": p.unit, "start": start[p.name], "tuned": best[p.name]}
            for p in space.parameters
        ]
        if isinstance(self.best, ObserverConfig):
            rows.append(
                {
                    "parameter": "R (held)",
                    "unit": "m^2",
                    "start": self.start.R,
                    "tuned": self.best.R,
                }
            )
        rows.append(
            {
                "parameter": "geometric-mean NRMSE",
                "unit": "%",
                "start": self.start_evaluation.mean_nrmse_percent,
                "tuned": self.best_evaluation.mean_nrmse_percent,
            }
        )
        rows.append(
            {
                "parameter": "observer bandwidth",
                "unit": "Hz",
                "start": self.extra.get("start_bandwidth_hz"),
                "tuned": self.extra.get("best_bandwidth_hz"),
            }
        )
        return rows

    def record(self) -> dict[str, Any]:
        """The contents of ``tune.json``: settings, the comparison and the history.

        Returns
        -------
        dict
            JSON-ready.
        """
        return {
            "nanostage_version": __version__,
            "compensator": self.compensator,
            "trajectories": list(self.trajectories),
            "budget": self.budget,
            "seed": self.seed,
            "bandwidth_hz": self.bandwidth_hz,
            "objective": "geometric mean of the NRMSE over the runs (mean log10 NRMSE)",
            "comparison": self.comparison(),
            "history": [
                {
                    "index": e.index,
                    "mean_nrmse_percent": e.mean_nrmse_percent,
                    "stable": e.stable,
                    "rejected_by_analysis": e.rejected or None,
                    **(
                        {"parameters": dict(e.parameters)}
                        if self.space is not None
                        else {"Q": list(e.config.Q)}
                    ),
                }
                for e in self.history
            ],
            **self.extra,
        }

    def summary(self) -> dict[str, Any]:
        """The search's entries of a summary: :meth:`record` without the version.

        Returns
        -------
        dict
            JSON-ready.
        """
        return {k: v for k, v in self.record().items() if k != "nanostage_version"}

    def save(self, out: Path) -> Section:
        """Write :attr:`file_name`, ``tune.json`` and ``convergence.png`` into ``out``.

        Parameters
        ----------
        out : pathlib.Path
            Folder (created if missing).

        Returns
        -------
        Section
            The comparison table and the convergence figure.
        """
        from .figures import save_convergence

        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        self.best.to_toml(out / self.file_name)
        atomic_write_text(out / "tune.json", json.dumps(self.record(), indent=2) + "\n")
        path = save_convergence(self, out / "convergence.png")
        rows = [
            [(escape(r["parameter"]), ""), (escape(r["unit"]), "")]
            + [(escape("-" if r[k] is None else f"{r[k]:.4g}"), "num") for k in ("start", "tuned")]
            for r in self.comparison()
        ]
        body = table("tune-table", ("parameter", "unit", "start", "tuned"), rows)
        caption = "Objective of every candidate and the best so far."
        title = "Observer tuning" if self.space is None else f"Tuning of {self.compensator}"
        return Section(title, body, (Figure("convergence", path, caption),))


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

    from scipy.optimize import minimize  # at call time: keeps `import nanostage` light

    t0 = time.perf_counter()
    local = executor is None and n_workers > 1 and len(runs) > 1 and can_fork()
    if local:
        run_one(runs[-1], stage, plant, bandwidth_hz, start, start, seed)  # compile before forking
    with process_pool(n_workers if local else 1) as pool:
        simplex = [u0] + [u0 + np.eye(u0.size)[i] * (1.0 if i < 4 else 0.5) for i in range(u0.size)]
        minimize(
            objective,
            u0,
            args=(executor if executor is not None else pool,),
            method="Nelder-Mead",
            options={
                "maxfev": budget,
                "initial_simplex": np.array(simplex),
                "xatol": 1e-3,
                "fatol": 1e-4,
            },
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
    if out is not None:
        with staged_directory(out, meta={"wall_time_s": result.wall_time_s}) as staged:
            result.save(staged)
    return result
