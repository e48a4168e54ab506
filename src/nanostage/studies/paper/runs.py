"""The runs of the founding paper's study: what each is, how it is simulated and measured."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ...compensators import Compensator, CompensatorConfig, ObserverConfig, design_for
from ...control import PID
from ...sim import SimulationResult, simulate
from ...stage import Stage
from ...trajectory import Trajectory, point_to_point, sine
from ..controllers import Controller, build_controller, compensator_kinds
from . import data


@dataclass(frozen=True)
class RunSpec:
    """One run of the study.

    Parameters
    ----------
    kind : str
        ``"sine"`` or ``"linear"``.
    controller : Controller or str
        PID alone, with the constant-R observer or with the velocity-scaled R (the
        paper's), or a registered compensator kind beside the PID (``"dob"``, ``"eso"``,
        ...: :func:`~nanostage.studies.controllers.compensator_kinds`).
    frequency_hz : float
        Sine frequency (Hz); 0 for the linear move.
    amplitude_m : float
        Sine amplitude (m); the distance for the linear move.
    keep : bool
        Keep the whole signal (for figures), not only the metrics.
    """

    kind: str
    controller: Controller | str
    frequency_hz: float = 0.0
    amplitude_m: float = 0.0
    keep: bool = False

    def __post_init__(self) -> None:
        label = str(self.controller)
        if label in {c.value for c in Controller}:
            object.__setattr__(self, "controller", Controller(label))
        elif label not in compensator_kinds() or label == "none":
            allowed = (*Controller, *compensator_kinds()[1:])
            raise ValueError(f"controller must be one of {', '.join(allowed)}, got {label!r}")
        else:
            object.__setattr__(self, "controller", label)

    @property
    def name(self) -> str:
        """A readable label, e.g. ``sine 0.5 Hz 2000 nm pid``."""
        if self.kind == "sine":
            return f"sine {self.frequency_hz:g} Hz {self.amplitude_m * 1e9:g} nm {self.controller}"
        return f"linear {self.controller}"


#: the compensator kinds the paper's own runs already cover (constant R on the sines and
#: the move, the velocity-scaled R on the move)
PAPER_KINDS = ("kalman", "kalman-adaptive")


def extra_kinds(compensators: Sequence[str] | str = PAPER_KINDS) -> tuple[str, ...]:
    """The kinds of ``compensators`` that add runs beside the paper's controllers.

    Parameters
    ----------
    compensators : sequence of str or ``"all"``
        Registered compensator kinds; ``"all"`` for every one.

    Returns
    -------
    tuple of str
        The kinds, in the given order without repeats, less :data:`PAPER_KINDS` (whose
        runs are the paper's own, ``pid+kf`` and ``pid+kf-adaptive``).

    Raises
    ------
    ValueError
        For an unknown kind, naming it and the allowed kinds.
    """
    kinds = compensator_kinds()[1:]
    items = kinds if compensators == "all" else tuple(compensators)
    bad = [k for k in items if k not in kinds]
    if bad:
        raise ValueError(
            f"compensators must be 'all' or a list of {', '.join(kinds)}, got {', '.join(bad)}"
        )
    return tuple(k for k in dict.fromkeys(items) if k not in PAPER_KINDS)


def paper_runs(compensators: Sequence[str] | str = PAPER_KINDS) -> list[RunSpec]:
    """The 24 sine runs and 3 linear-move runs of the paper, in the paper's order, then
    the same sines and move with each further compensator.

    Parameters
    ----------
    compensators : sequence of str or ``"all"``
        Compensator kinds (:func:`extra_kinds`); the paper's by default (no further runs).

    Returns
    -------
    list of RunSpec
        Sines (every frequency x amplitude, PID alone and with the constant-R observer),
        then the linear move with the PID alone, constant R and adaptive R; then, per
        further kind, its 12 sines and its move. The runs whose signals the figures show
        are marked ``keep`` (the 0.5 Hz / 2000 nm sine and the move).
    """
    runs = [
        RunSpec("sine", c, f, a, keep=(f == 0.5 and a == 2e-6))
        for f in data.SINE_FREQUENCIES_HZ
        for a in data.SINE_AMPLITUDES_M
        for c in (Controller.PID, Controller.PID_KF)
    ]
    runs += [RunSpec("linear", c, 0.0, data.LINEAR_DISTANCE_M, keep=True) for c in Controller]
    for kind in extra_kinds(compensators):
        runs += [
            RunSpec("sine", kind, f, a, keep=(f == 0.5 and a == 2e-6))
            for f in data.SINE_FREQUENCIES_HZ
            for a in data.SINE_AMPLITUDES_M
        ]
        runs.append(RunSpec("linear", kind, 0.0, data.LINEAR_DISTANCE_M, keep=True))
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
        data.LINEAR_DISTANCE_M,
        data.LINEAR_MAX_VELOCITY,
        data.LINEAR_MAX_ACCELERATION,
        data.LINEAR_MAX_JERK,
        rate,
        dwell=data.LINEAR_DWELL_S,
        return_trip=True,
        origin_dwell=data.LINEAR_DWELL_S,
    )


def peak_to_motion_edge(result: SimulationResult, start: float = 0.0) -> float:
    """Time from the peak error to the nearest start or stop of the reference's motion (s).

    The motion is where ``|dx_ref/dt|`` exceeds 1e-3 of the paper's cruise velocity; on
    the linear move its edges are the starts and stops around the reversal.

    Parameters
    ----------
    result : SimulationResult
        A run.
    start : float
        Look for the peak from this time on (s).

    Returns
    -------
    float
        Seconds (``inf`` if the reference never starts or stops, or the run diverged).
    """
    w = result.t >= start
    if not result.stable or np.count_nonzero(w) < 2:
        return math.inf
    t, err = result.t[w], result.error[w]
    k = int(np.argmax(np.abs(err)))
    moving = np.abs(np.gradient(result.reference[w], t)) > 1e-3 * data.LINEAR_MAX_VELOCITY
    edges = t[np.flatnonzero(np.diff(moving.astype(np.int8)))]
    return float(np.min(np.abs(edges - t[k]))) if edges.size else math.inf


def metric_start(spec: RunSpec) -> float:
    """Start of the metric window (s): after the sine's start-up periods; 0 for the move.

    Parameters
    ----------
    spec : RunSpec
        The run.

    Returns
    -------
    float
        Seconds from the start of the run.
    """
    if spec.kind == "sine":
        return data.SINE_STARTUP_PERIODS / spec.frequency_hz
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
    limit_cycle : bool
        The error kept oscillating over the metric window (see
        :class:`~nanostage.SimulationResult`).
    tracking : bool or None
        The position followed the reference over the metric window.
    peak_to_reversal_s : float
        Time from the peak error to the nearest start or stop of the motion (s;
        :func:`peak_to_motion_edge`), for the linear move; NaN for the sines.
    result : SimulationResult or None
        The whole run, if kept.
    """

    spec: RunSpec
    nrmse_percent: float
    rms_error_nm: float
    peak_error_nm: float
    stable: bool
    reason: str
    limit_cycle: bool = False
    tracking: bool | None = True
    peak_to_reversal_s: float = math.nan
    result: SimulationResult | None = None


def run_one(
    spec: RunSpec,
    stage: Stage,
    plant: Stage,
    bandwidth_hz: float,
    config: ObserverConfig,
    adaptive: ObserverConfig,
    seed: int,
    pid_options: dict[str, float] | None = None,
    design: ObserverConfig | CompensatorConfig | None = None,
) -> RunOutcome:
    """Simulate one spec on ``plant`` with the controller designed on ``stage``.

    Parameters
    ----------
    spec : RunSpec
        The run.
    stage : Stage
        The nominal stage: the PID, the observer and the reference's rate come from it.
    plant : Stage
        The stage simulated.
    bandwidth_hz : float
        PID crossover (Hz).
    config : ObserverConfig
        Observer tuning with constant R.
    adaptive : ObserverConfig
        Observer tuning with velocity-scaled R.
    seed : int
        Noise seed.
    pid_options : dict, optional
        Further arguments of :meth:`PID.for_stage`.
    design : ObserverConfig or CompensatorConfig, optional
        A file's design (``nanostage tune``'s) of the further kind ``spec.controller``
        (:func:`~nanostage.compensators.design_for` on ``stage``); its default design if
        omitted.

    Returns
    -------
    RunOutcome
        Metrics (and the signals if ``spec.keep``).
    """
    if design is not None:
        pid, _ = build_controller(Controller.PID, stage, bandwidth_hz, pid_options=pid_options)
        return run_with(
            spec, stage, plant, pid, design_for(str(spec.controller), stage, design), seed
        )
    pid, compensator = build_controller(
        spec.controller,
        stage,
        bandwidth_hz,
        config=config,
        adaptive=adaptive,
        pid_options=pid_options,
    )
    return run_with(spec, stage, plant, pid, compensator, seed)


def reference(spec: RunSpec, stage: Stage) -> Trajectory:
    """The reference of a run, sampled at the nominal stage's control rate.

    Parameters
    ----------
    spec : RunSpec
        The run.
    stage : Stage
        The nominal stage.

    Returns
    -------
    Trajectory
        One start-up and the evaluated periods of the sine, or :func:`linear_move`.
    """
    if spec.kind == "sine":
        periods = data.SINE_STARTUP_PERIODS + data.SINE_EVALUATED_PERIODS
        return sine(
            spec.amplitude_m, spec.frequency_hz, periods / spec.frequency_hz, stage.control_rate
        )
    return linear_move(stage.control_rate)


def run_with(
    spec: RunSpec,
    stage: Stage,
    plant: Stage,
    pid: PID,
    compensator: Compensator | None,
    seed: int,
) -> RunOutcome:
    """Simulate one spec on ``plant`` with a PID and a compensator already designed.

    Parameters
    ----------
    spec : RunSpec
        The run (its ``controller`` only labels it here).
    stage : Stage
        The nominal stage (the reference's rate).
    plant : Stage
        The stage simulated.
    pid : PID
        The feedback controller.
    compensator : Compensator or None
        Fed forward beside the PID (designed on ``stage``, e.g. a tuning candidate).
    seed : int
        Noise seed.

    Returns
    -------
    RunOutcome
        Metrics (and the signals if ``spec.keep``).
    """
    ref = reference(spec, stage)
    start = metric_start(spec)
    result = simulate(plant, ref, pid, compensator, seed=seed, metric_start=start)
    errors = result.tracking_errors(start)
    return RunOutcome(
        spec=spec,
        nrmse_percent=errors.nrmse_percent,
        rms_error_nm=errors.rms * 1e9,
        peak_error_nm=errors.peak * 1e9,
        stable=result.stable,
        reason=result.reason,
        limit_cycle=result.limit_cycle,
        tracking=result.tracking,
        peak_to_reversal_s=(
            peak_to_motion_edge(result, start) if spec.kind == "linear" else math.nan
        ),
        result=result if spec.keep else None,
    )


class StudyView(Protocol):
    """What the figures, the comparison and the report section read from the study.

    :class:`~nanostage.studies.paper.study.Reproduction` has all of it; the comparison
    reads only the two row methods.
    """

    outcomes: list[RunOutcome]
    stage: Stage
    plant: Stage
    pid: PID
    config: ObserverConfig
    adaptive: ObserverConfig
    bandwidth_hz: float
    seed: int
    wall_time_s: float
    label: str
    pid_options: dict[str, float]

    def sine_rows(self) -> list[dict[str, Any]]:
        """Rows of ``sine_nrmse.csv``."""
        ...

    def linear_rows(self) -> list[dict[str, Any]]:
        """Rows of ``linear.csv``."""
        ...
