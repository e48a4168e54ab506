"""Run the founding paper's experimental study on a stage: sine sweep and linear move."""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _validate as check
from ..compensators import ObserverConfig
from ..control import PID
from ..sim import SimulationResult, simulate
from ..stage import Stage
from ..trajectory import Trajectory, point_to_point, sine
from . import paper


@dataclass(frozen=True)
class RunSpec:
    """One run of the study.

    Parameters
    ----------
    kind : str
        ``"sine"`` or ``"linear"``.
    controller : str
        ``"pid"``, ``"pid+kf"`` (constant R) or ``"pid+kf-adaptive"`` (velocity-scaled R).
    frequency_hz : float
        Sine frequency (Hz); 0 for the linear move.
    amplitude_m : float
        Sine amplitude (m); the distance for the linear move.
    keep : bool
        Keep the whole signal (for figures), not only the metrics.
    """

    kind: str
    controller: str
    frequency_hz: float = 0.0
    amplitude_m: float = 0.0
    keep: bool = False

    @property
    def name(self) -> str:
        """A readable label, e.g. ``sine 0.5 Hz 2000 nm pid``."""
        if self.kind == "sine":
            return f"sine {self.frequency_hz:g} Hz {self.amplitude_m * 1e9:g} nm {self.controller}"
        return f"linear {self.controller}"


def paper_runs() -> list[RunSpec]:
    """The 24 sine runs and 3 linear-move runs of the paper, in the paper's order.

    Returns
    -------
    list of RunSpec
        Sines (every frequency x amplitude, PID alone and with the constant-R observer),
        then the linear move with the PID alone, constant R and adaptive R. The runs
        whose signals the figures show are marked ``keep``.
    """
    runs = [
        RunSpec("sine", c, f, a, keep=(f == 0.5 and a == 2e-6))
        for f in paper.SINE_FREQUENCIES_HZ
        for a in paper.SINE_AMPLITUDES_M
        for c in paper.CONTROLLERS[:2]
    ]
    runs += [
        RunSpec("linear", c, 0.0, paper.LINEAR_DISTANCE_M, keep=True) for c in paper.CONTROLLERS
    ]
    return runs


def linear_move(rate: float) -> Trajectory:
    """The paper's 10 mm move with return (dwell before, between and after the legs).

    Parameters
    ----------
    rate : float
        Sample rate (Hz).

    Returns
    -------
    Trajectory
        The jerk-limited move.
    """
    return point_to_point(
        paper.LINEAR_DISTANCE_M,
        paper.LINEAR_MAX_VELOCITY,
        paper.LINEAR_MAX_ACCELERATION,
        paper.LINEAR_MAX_JERK,
        rate,
        dwell=paper.LINEAR_DWELL_S,
        return_trip=True,
        origin_dwell=paper.LINEAR_DWELL_S,
    )


def metric_start(spec: RunSpec) -> float:
    """Start of the metric window (s): after the sine's start-up periods; 0 for the move."""
    if spec.kind == "sine":
        return paper.SINE_STARTUP_PERIODS / spec.frequency_hz
    return 0.0


@dataclass(frozen=True)
class RunOutcome:
    """Metrics of one run, and its signals when the spec asked to keep them.

    Parameters
    ----------
    spec : RunSpec
        What was run.
    nrmse_percent : float
        NRMSE over the metric window (%).
    rms_error_nm : float
        RMS error over the window (nm).
    peak_error_nm : float
        Peak error over the window (nm).
    stable : bool
        The run's stability flag.
    reason : str
        Why not stable ("" if stable).
    result : SimulationResult or None
        The whole run, if kept.
    """

    spec: RunSpec
    nrmse_percent: float
    rms_error_nm: float
    peak_error_nm: float
    stable: bool
    reason: str
    result: SimulationResult | None = None


def run_one(
    spec: RunSpec,
    stage: Stage,
    pid: PID,
    config: ObserverConfig,
    adaptive: ObserverConfig,
    seed: int,
) -> RunOutcome:
    """Simulate one spec and measure it over its metric window.

    Parameters
    ----------
    spec : RunSpec
        The run.
    stage : Stage
        The plant.
    pid : PID
        The controller (the same for every run).
    config : ObserverConfig
        Observer tuning with constant R.
    adaptive : ObserverConfig
        Observer tuning with velocity-scaled R.
    seed : int
        Noise seed.

    Returns
    -------
    RunOutcome
        Metrics (and the signals if ``spec.keep``).
    """
    if spec.kind == "sine":
        periods = paper.SINE_STARTUP_PERIODS + paper.SINE_EVALUATED_PERIODS
        ref = sine(
            spec.amplitude_m, spec.frequency_hz, periods / spec.frequency_hz, stage.control_rate
        )
    else:
        ref = linear_move(stage.control_rate)
    observer = None
    if spec.controller != "pid":
        cfg = adaptive if spec.controller.endswith("adaptive") else config
        observer = cfg.build(stage.mass, stage.force_constant, stage.control_period)
    result = simulate(stage, ref, pid, observer, seed=seed)
    start = metric_start(spec)
    return RunOutcome(
        spec=spec,
        nrmse_percent=result.nrmse(start),
        rms_error_nm=result.rms_error(start) * 1e9,
        peak_error_nm=result.peak_error(start) * 1e9,
        stable=result.stable,
        reason=result.reason,
        result=result if spec.keep else None,
    )


@dataclass(frozen=True)
class Reproduction:
    """The study's outcome: every run's metrics, the kept signals, what was used.

    Parameters
    ----------
    outcomes : list of RunOutcome
        One per run of :func:`paper_runs`, in that order.
    stage : Stage
        The plant.
    pid : PID
        The controller.
    config : ObserverConfig
        Observer tuning (constant R).
    adaptive : ObserverConfig
        Observer tuning (adaptive R).
    bandwidth_hz : float
        PID crossover.
    seed : int
        Noise seed.
    wall_time_s : float
        Wall time of the runs (s).
    extra : dict
        Further studies attached by the caller (e.g. the constant-R study).
    """

    outcomes: list[RunOutcome]
    stage: Stage
    pid: PID
    config: ObserverConfig
    adaptive: ObserverConfig
    bandwidth_hz: float
    seed: int
    wall_time_s: float
    extra: dict[str, Any] = field(default_factory=dict)

    def sine_rows(self) -> list[dict[str, Any]]:
        """Rows of ``sine_nrmse.csv``.

        Returns
        -------
        list of dict
            ``frequency_hz, amplitude_nm, controller, nrmse_percent, rms_error_nm,
            peak_error_nm`` per sine run.
        """
        return [
            {
                "frequency_hz": o.spec.frequency_hz,
                "amplitude_nm": o.spec.amplitude_m * 1e9,
                "controller": o.spec.controller,
                "nrmse_percent": o.nrmse_percent,
                "rms_error_nm": o.rms_error_nm,
                "peak_error_nm": o.peak_error_nm,
            }
            for o in self.outcomes
            if o.spec.kind == "sine"
        ]

    def linear_rows(self) -> list[dict[str, Any]]:
        """Rows of ``linear.csv``.

        Returns
        -------
        list of dict
            ``controller, nrmse_percent, rms_error_nm, peak_error_nm, stable`` per run.
        """
        return [
            {
                "controller": o.spec.controller,
                "nrmse_percent": o.nrmse_percent,
                "rms_error_nm": o.rms_error_nm,
                "peak_error_nm": o.peak_error_nm,
                "stable": o.stable,
            }
            for o in self.outcomes
            if o.spec.kind == "linear"
        ]

    def nrmse(
        self, kind: str, controller: str, frequency_hz: float = 0.0, amplitude_m: float = 0.0
    ) -> float:
        """NRMSE (%) of one run of the study.

        Parameters
        ----------
        kind : str
            ``"sine"`` or ``"linear"``.
        controller : str
            ``"pid"``, ``"pid+kf"`` or ``"pid+kf-adaptive"``.
        frequency_hz : float
            Sine frequency (Hz).
        amplitude_m : float
            Sine amplitude (m).

        Returns
        -------
        float
            The run's NRMSE (%).
        """
        return self._outcome(kind, controller, frequency_hz, amplitude_m).nrmse_percent

    def _outcome(self, kind, controller, frequency_hz=0.0, amplitude_m=0.0) -> RunOutcome:
        for o in self.outcomes:
            s = o.spec
            if (
                s.kind == kind
                and s.controller == controller
                and (
                    kind == "linear"
                    or (
                        np.isclose(s.frequency_hz, frequency_hz)
                        and np.isclose(s.amplitude_m, amplitude_m)
                    )
                )
            ):
                return o
        raise KeyError(f"no run {kind} {controller} {frequency_hz} {amplitude_m}")

    def result(self, kind: str, controller: str) -> SimulationResult:
        """The kept signals of a figure run (the 0.5 Hz / 2000 nm sine or the move).

        Parameters
        ----------
        kind : str
            ``"sine"`` or ``"linear"``.
        controller : str
            The controller label.

        Returns
        -------
        SimulationResult
            The whole run.
        """
        o = self._outcome(kind, controller, 0.5, 2e-6)
        if o.result is None:  # pragma: no cover - paper_runs keeps these
            raise KeyError(f"run {kind} {controller} was not kept")
        return o.result


def _pool_run(args: tuple) -> RunOutcome:
    return run_one(*args)


def reproduce(
    stage: Stage | None = None,
    *,
    config: ObserverConfig | None = None,
    adaptive: ObserverConfig | None = None,
    bandwidth_hz: float = paper.DEFAULT_BANDWIDTH_HZ,
    seed: int = 0,
    workers: int | None = None,
    progress: Callable[[RunOutcome], None] | None = None,
) -> Reproduction:
    """Run the founding paper's study (24 sine runs, 3 linear-move runs) on ``stage``.

    Every run uses the same PID, ``PID.for_stage(stage, bandwidth_hz)``. Sines run for
    one start-up period plus two evaluated periods; their metrics cover the two evaluated
    periods. The linear move (10 mm with return, 1 s rests) is evaluated over its whole
    length. Independent runs go to ``workers`` processes (forked, so compiled kernels are
    shared); results do not depend on the number of workers.

    Parameters
    ----------
    stage : Stage, optional
        The plant; ``Stage.default()`` if omitted.
    config : ObserverConfig, optional
        Observer tuning with constant R; the paper's if omitted.
    adaptive : ObserverConfig, optional
        Observer tuning with velocity-scaled R; the paper's Q and R with
        ``VelocityScaledR.paper()`` if omitted.
    bandwidth_hz : float
        PID crossover (Hz).
    seed : int
        Noise seed of every run.
    workers : int, optional
        Processes to use; the machine's CPU count (at most 2 on fork-less systems, 1).
    progress : callable, optional
        Called with each :class:`RunOutcome` as it completes.

    Returns
    -------
    Reproduction
        Metrics of every run, the figure runs' signals, and what was used.
    """
    stage = Stage.default() if stage is None else stage
    config = ObserverConfig.paper() if config is None else config
    if adaptive is None:
        adaptive = ObserverConfig(config.Q, config.R, ObserverConfig.paper(True).r_schedule)
    seed = check.integer("seed", seed, 0, 2**32 - 1)
    pid = PID.for_stage(stage, bandwidth_hz)
    specs = paper_runs()
    # longest runs first, so the pool ends together
    order = sorted(range(len(specs)), key=lambda i: -_cost(specs[i]))
    if workers is None:
        n_workers = os.cpu_count() or 1
    else:
        n_workers = check.integer("workers", workers, 1, 64)
    outcomes: list[RunOutcome | None] = [None] * len(specs)
    t0 = time.perf_counter()
    jobs = [(specs[i], stage, pid, config, adaptive, seed) for i in order]
    if n_workers > 1 and "fork" in multiprocessing.get_all_start_methods():
        # compile (or load) the loop here once: the forked workers inherit it
        simulate(
            stage,
            sine(1e-6, 100.0, 0.002, stage.control_rate),
            pid,
            config.build(stage.mass, stage.force_constant, stage.control_period),
        )
        ctx = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx) as pool:
            for i, outcome in zip(order, pool.map(_pool_run, jobs), strict=True):
                outcomes[i] = outcome
                if progress is not None:
                    progress(outcome)
    else:
        for i, job in zip(order, jobs, strict=True):
            outcomes[i] = run_one(*job)
            if progress is not None:
                progress(outcomes[i])
    return Reproduction(
        outcomes=[o for o in outcomes if o is not None],
        stage=stage,
        pid=pid,
        config=config,
        adaptive=adaptive,
        bandwidth_hz=bandwidth_hz,
        seed=seed,
        wall_time_s=time.perf_counter() - t0,
    )


def _cost(spec: RunSpec) -> float:
    if spec.kind == "linear":
        return 60.0
    return (paper.SINE_STARTUP_PERIODS + paper.SINE_EVALUATED_PERIODS) / spec.frequency_hz
