"""The runs of the comparison: which compensator on which trajectory, and one run."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ...compensators import Compensator
from ...control import PID
from ...sim import simulate
from ...sim.plot import envelope
from ...stage import Stage
from ...trajectory import sine
from ..controllers import build_compensator
from ..paper import data
from ..paper.runs import linear_move

#: the trajectory sets of ``--trajectories``
TRAJECTORIES = ("sine-grid", "linear")
#: the paper's headline sine, whose errors the figure overlays
HEADLINE = (0.5, 2e-6)


@dataclass(frozen=True)
class CompareCase:
    """One run: a compensator kind on a trajectory.

    Parameters
    ----------
    compensator : str
        A kind of :func:`~nanostage.studies.controllers.compensator_kinds`.
    trajectory : str
        ``"sine"`` or ``"linear"``.
    frequency_hz : float
        Sine frequency (Hz); 0 for the linear move.
    amplitude_m : float
        Sine amplitude, or the move's distance (m).
    stage : Stage
        The nominal stage (PID and compensator are designed on it).
    plant : Stage
        The stage simulated.
    bandwidth_hz : float
        PID crossover (Hz).
    seed : int
        Noise seed.
    built : Compensator, optional
        The compensator of ``compensator`` designed on ``stage`` (built once per kind by
        :func:`cases`; None for the PID alone).
    pid_options : mapping
        Further arguments of :meth:`PID.for_stage` (a preset's, :mod:`nanostage.presets`).
    """

    compensator: str
    trajectory: str
    frequency_hz: float
    amplitude_m: float
    stage: Stage
    plant: Stage
    bandwidth_hz: float
    seed: int
    built: Compensator | None = None
    pid_options: Mapping[str, float] = field(default_factory=dict)

    @property
    def keep(self) -> bool:
        """The error signal is kept (headline sine and the linear move) for the figure."""
        if self.trajectory == "linear":
            return True
        return (self.frequency_hz, self.amplitude_m) == HEADLINE


@dataclass(frozen=True)
class CompareOutcome:
    """Metrics of one case (and its error signal if kept).

    Parameters
    ----------
    case : CompareCase
        What was run.
    nrmse_percent, rms_error_nm, peak_error_nm : float
        Over the metric window (the paper's: after the sine's first period; the whole
        linear move).
    stable : bool
        The run neither diverged nor stayed saturated.
    t, error : numpy.ndarray or None
        Time (s) and tracking error (m) of a kept run, thinned to 4000 points keeping
        every extreme (:func:`nanostage.sim.plot.envelope`).
    """

    case: CompareCase
    nrmse_percent: float
    rms_error_nm: float
    peak_error_nm: float
    stable: bool
    t: np.ndarray | None = None
    error: np.ndarray | None = None

    def row(self) -> dict:
        """The compare.csv row of this run.

        Returns
        -------
        dict
            compensator, trajectory, frequency_hz, amplitude_nm, nrmse_percent,
            rms_error_nm, peak_error_nm, stable.
        """
        c = self.case
        return {
            "compensator": c.compensator,
            "trajectory": c.trajectory,
            "frequency_hz": c.frequency_hz,
            "amplitude_nm": round(c.amplitude_m * 1e9, 6),
            "nrmse_percent": self.nrmse_percent,
            "rms_error_nm": self.rms_error_nm,
            "peak_error_nm": self.peak_error_nm,
            "stable": self.stable,
        }


def cases(
    compensators: tuple[str, ...],
    trajectories: tuple[str, ...],
    stage: Stage,
    plant: Stage,
    bandwidth_hz: float,
    seed: int,
    sines: tuple[tuple[float, float], ...] | None = None,
    pid_options: Mapping[str, float] | None = None,
) -> list[CompareCase]:
    """Every compensator on every trajectory of the sets asked for.

    Parameters
    ----------
    compensators : tuple of str
        Kinds, ``"none"`` for the PID alone.
    trajectories : tuple of str
        Of :data:`TRAJECTORIES`.
    stage, plant : Stage
        Nominal and simulated stage.
    bandwidth_hz : float
        PID crossover (Hz).
    seed : int
        Noise seed of every run.
    sines : tuple of (float, float), optional
        ``(frequency_hz, amplitude_m)`` of the sine grid; the paper's 3 x 4 if omitted.
    pid_options : mapping, optional
        Further arguments of :meth:`PID.for_stage`, the same for every case.

    Returns
    -------
    list of CompareCase
        Sines first (frequency, then amplitude), then the linear move, per compensator.
    """
    grid = sines or tuple((f, a) for f in data.SINE_FREQUENCIES_HZ for a in data.SINE_AMPLITUDES_M)
    opts = dict(pid_options or {})
    out = []
    for kind in compensators:
        comp = build_compensator(kind, stage)
        if "sine-grid" in trajectories:
            out += [
                CompareCase(kind, "sine", f, a, stage, plant, bandwidth_hz, seed, comp, opts)
                for f, a in grid
            ]
        if "linear" in trajectories:
            dist = data.LINEAR_DISTANCE_M
            out.append(
                CompareCase(kind, "linear", 0.0, dist, stage, plant, bandwidth_hz, seed, comp, opts)
            )
    return out


def run_case(case: CompareCase) -> CompareOutcome:
    """Simulate one case (module level: it runs in worker processes).

    Parameters
    ----------
    case : CompareCase
        The run.

    Returns
    -------
    CompareOutcome
        Its metrics, and the error signal if ``case.keep``.
    """
    stage = case.stage
    if case.trajectory == "sine":
        periods = data.SINE_STARTUP_PERIODS + data.SINE_EVALUATED_PERIODS
        ref = sine(
            case.amplitude_m, case.frequency_hz, periods / case.frequency_hz, stage.control_rate
        )
        start = data.SINE_STARTUP_PERIODS / case.frequency_hz
    else:
        ref = linear_move(stage.control_rate)
        start = 0.0
    pid = PID.for_stage(stage, case.bandwidth_hz, **case.pid_options)
    res = simulate(case.plant, ref, pid, case.built, seed=case.seed, metric_start=start)
    t = err = None
    if case.keep:
        t, err = envelope(res.t, res.error, 4000)
    errors = res.tracking_errors(start)
    return CompareOutcome(
        case=case,
        nrmse_percent=errors.nrmse_percent,
        rms_error_nm=errors.rms * 1e9,
        peak_error_nm=errors.peak * 1e9,
        stable=res.stable,
        t=t,
        error=err,
    )
