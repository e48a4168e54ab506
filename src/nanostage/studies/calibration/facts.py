"""The founding paper's PID-only facts, and how they are measured on a stage.

The paper measured without the observer (PID alone, "well tuned nonlinear PID"):

- Fig. 4: NRMSE 8.42 % at 0.5 Hz / 2000 nm, with a significant phase shift between the
  reference and the position;
- Fig. 6: the PID NRMSE falls with the amplitude and is "relatively independent" of the
  frequency (0.5, 1, 1.5 Hz x 1000 to 10000 nm);
- Fig. 8: on the 10 mm linear move, an error of almost 2000 nm at peak, at the motion
  reversals.

:func:`measure_pid_facts` runs these PID-only experiments on a (stage, PID design) and
returns the numbers the calibration fits (:mod:`.search`). Nothing here runs the
observer: the observer's results are the prediction, not the fit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...control import PID
from ...sim import simulate
from ...stage import Stage
from ...trajectory import point_to_point, sine
from ..paper import data

#: Fig. 4: PID NRMSE at 0.5 Hz / 2000 nm (%)
PAPER_PID_NRMSE = 8.42
#: Fig. 8: PID peak error on the linear move ("almost 2000 nm")
PAPER_PID_LINEAR_PEAK_NM = 2000.0
#: "significant phase shift" (Fig. 4): at least this lag of the position's fundamental
#: (degrees). nanostage's reading: a pure lag phi gives NRMSE ~ phi (rad), so 8.42 %
#: made mostly of lag is about 4.8 deg; half of it is "significant".
MIN_PHASE_LAG_DEG = 2.4
#: a peak "at the reversals": within this time (s) of a start or stop of the motion
REVERSAL_WINDOW_S = 0.5


@dataclass(frozen=True)
class PidDesign:
    """The PID design the paper does not publish: :meth:`PID.for_stage`'s arguments.

    Parameters
    ----------
    bandwidth_hz : float
        Crossover (Hz).
    integral_ratio : float
        ``w_c / w_i``, in [2, 100].
    phase_margin_deg : float
        Phase margin (degrees).
    nonlinear_gain : float
        ``alpha`` of the error-dependent gain (0: linear PID).
    nonlinear_width : float
        ``e0`` of the gain (m).
    """

    bandwidth_hz: float = 80.0
    integral_ratio: float = 6.0
    phase_margin_deg: float = 45.0
    nonlinear_gain: float = 0.0
    nonlinear_width: float = 1e-6

    def options(self) -> dict[str, float]:
        """Keyword arguments of :meth:`PID.for_stage` beyond ``bandwidth_hz``.

        Returns
        -------
        dict
            ``integral_ratio``, ``phase_margin_deg``, ``nonlinear_gain``,
            ``nonlinear_width``.
        """
        return {
            "integral_ratio": self.integral_ratio,
            "phase_margin_deg": self.phase_margin_deg,
            "nonlinear_gain": self.nonlinear_gain,
            "nonlinear_width": self.nonlinear_width,
        }

    def build(self, stage: Stage) -> PID:
        """The PID on the nominal ``stage``.

        Parameters
        ----------
        stage : Stage
            Nominal stage.

        Returns
        -------
        PID
            ``PID.for_stage(stage, bandwidth_hz, **options())``.
        """
        return PID.for_stage(stage, self.bandwidth_hz, **self.options())


def phase_lag_deg(t: np.ndarray, reference: np.ndarray, position: np.ndarray, f: float) -> float:
    """Lag of the position's fundamental behind the reference's (degrees, > 0 lagging).

    Projection on ``exp(-j 2 pi f t)`` over whole periods (the discrete Fourier
    coefficient at ``f``).

    Parameters
    ----------
    t, reference, position : numpy.ndarray
        Time (s) and the two signals over whole periods.
    f : float
        The sine's frequency (Hz).

    Returns
    -------
    float
        ``arg(R) - arg(X)`` in degrees, wrapped to (-180, 180].
    """
    w = np.exp(-2j * np.pi * f * t)
    lag = np.angle(np.sum(reference * w)) - np.angle(np.sum(position * w))
    return float(np.degrees(np.angle(np.exp(1j * lag))))


def _sine_run(stage: Stage, pid: PID, f: float, a: float, seed: int) -> dict[str, float]:
    periods = data.SINE_STARTUP_PERIODS + data.SINE_EVALUATED_PERIODS
    ref = sine(a, f, periods / f, stage.control_rate)
    start = data.SINE_STARTUP_PERIODS / f
    r = simulate(stage, ref, pid, None, seed=seed, metric_start=start)
    w = r.t >= start
    return {
        "nrmse_percent": r.nrmse(start) if r.stable else math.inf,
        "phase_lag_deg": phase_lag_deg(r.t[w], r.reference[w], r.measured_position[w], f)
        if r.stable
        else math.nan,
    }


def linear_run(stage: Stage, pid: PID, distance: float, seed: int) -> dict[str, float]:
    """The paper's move profile over ``distance`` with return, PID alone.

    Parameters
    ----------
    stage : Stage
        Plant (and nominal stage: the reference's rate).
    pid : PID
        Controller.
    distance : float
        Move length (m); the paper's is 10 mm. Any length that reaches the cruise
        velocity (about 0.5 mm) has the same reversals.
    seed : int
        Noise seed.

    Returns
    -------
    dict
        ``peak_error_nm``, ``nrmse_percent`` and ``peak_to_reversal_s`` (time from the
        peak to the nearest start or stop of the motion).
    """
    ref = point_to_point(
        distance,
        data.LINEAR_MAX_VELOCITY,
        data.LINEAR_MAX_ACCELERATION,
        data.LINEAR_MAX_JERK,
        stage.control_rate,
        dwell=data.LINEAR_DWELL_S,
        return_trip=True,
        origin_dwell=data.LINEAR_DWELL_S,
    )
    r = simulate(stage, ref, pid, None, seed=seed)
    if not r.stable:
        return {
            "peak_error_nm": math.inf,
            "nrmse_percent": math.inf,
            "peak_to_reversal_s": math.inf,
        }
    k = int(np.argmax(np.abs(r.error)))
    moving = np.abs(np.gradient(r.reference, r.t)) > 1e-3 * data.LINEAR_MAX_VELOCITY
    edges = r.t[np.flatnonzero(np.diff(moving.astype(np.int8)))]
    to_edge = float(np.min(np.abs(edges - r.t[k]))) if edges.size else math.inf
    return {
        "peak_error_nm": float(np.abs(r.error[k]) * 1e9),
        "nrmse_percent": r.nrmse(),
        "peak_to_reversal_s": to_edge,
    }


def fact_jobs(
    stage: Stage, design: PidDesign, *, linear_distance: float, seed: int = 0
) -> list[tuple]:
    """The independent runs of :func:`measure_pid_facts`, for a parallel map.

    Parameters
    ----------
    stage : Stage
        The stage (nominal and plant).
    design : PidDesign
        The PID design.
    linear_distance : float
        Length of the linear move (m).
    seed : int
        Noise seed.

    Returns
    -------
    list of tuple
        Arguments of :func:`run_fact_job`: 12 sines, then the move.
    """
    jobs: list[tuple] = [
        ("sine", stage, design, f, a, seed)
        for f in data.SINE_FREQUENCIES_HZ
        for a in data.SINE_AMPLITUDES_M
    ]
    jobs.append(("linear", stage, design, 0.0, linear_distance, seed))
    return jobs


def run_fact_job(job: tuple) -> dict[str, float]:
    """One run of :func:`fact_jobs` (module level, so process pools can pickle it).

    Parameters
    ----------
    job : tuple
        ``(kind, stage, design, frequency, amplitude_or_distance, seed)``.

    Returns
    -------
    dict
        The run's measurements; an unbuildable design gives infinities.
    """
    kind, stage, design, f, a, seed = job
    try:
        pid = design.build(stage)
    except ValueError:
        return {
            "nrmse_percent": math.inf,
            "phase_lag_deg": math.nan,
            "peak_error_nm": math.inf,
            "peak_to_reversal_s": math.inf,
        }
    if kind == "sine":
        return _sine_run(stage, pid, f, a, seed)
    return linear_run(stage, pid, a, seed)


def collect_facts(results: list[dict[str, float]]) -> dict[str, Any]:
    """The facts from the results of :func:`fact_jobs`, in its order.

    Parameters
    ----------
    results : list of dict
        One per job.

    Returns
    -------
    dict
        ``grid`` ({(f Hz, a nm): NRMSE %}), ``headline_nrmse_percent``,
        ``headline_phase_lag_deg``, ``frequency_spread`` (max / min over the
        frequencies, per amplitude nm), ``amplitude_falls`` (per frequency),
        ``linear_peak_error_nm``, ``linear_peak_to_reversal_s``, ``linear_nrmse_percent``.
    """
    keys = [(f, a * 1e9) for f in data.SINE_FREQUENCIES_HZ for a in data.SINE_AMPLITUDES_M]
    grid = {k: r["nrmse_percent"] for k, r in zip(keys, results[:-1], strict=True)}
    lags = {k: r["phase_lag_deg"] for k, r in zip(keys, results[:-1], strict=True)}
    amps = [a * 1e9 for a in data.SINE_AMPLITUDES_M]
    spread = {}
    for a in amps:
        v = np.array([grid[(f, a)] for f in data.SINE_FREQUENCIES_HZ])
        spread[a] = float(v.max() / v.min()) if np.all(np.isfinite(v)) else math.inf
    falls = {
        f: bool(np.all(np.diff([grid[(f, a)] for a in amps]) < 0)) for f in data.SINE_FREQUENCIES_HZ
    }
    lin = results[-1]
    return {
        "grid": grid,
        "headline_nrmse_percent": grid[(0.5, 2000.0)],
        "headline_phase_lag_deg": lags[(0.5, 2000.0)],
        "frequency_spread": spread,
        "amplitude_falls": falls,
        "linear_peak_error_nm": lin["peak_error_nm"],
        "linear_peak_to_reversal_s": lin["peak_to_reversal_s"],
        "linear_nrmse_percent": lin["nrmse_percent"],
    }


def measure_pid_facts(
    stage: Stage,
    design: PidDesign,
    *,
    linear_distance: float = data.LINEAR_DISTANCE_M,
    seed: int = 0,
    workers: int | None = 1,
) -> dict[str, Any]:
    """Run the PID-only experiments of the paper on ``stage`` and measure the facts.

    Parameters
    ----------
    stage : Stage
        The stage (nominal and plant).
    design : PidDesign
        The PID design.
    linear_distance : float
        Length of the linear move (m); the paper's 10 mm by default.
    seed : int
        Noise seed.
    workers : int, optional
        Processes (:func:`~nanostage.parallel.parallel_map`).

    Returns
    -------
    dict
        See :func:`collect_facts`.
    """
    from ...parallel import parallel_map

    jobs = fact_jobs(stage, design, linear_distance=linear_distance, seed=seed)
    return collect_facts(parallel_map(run_fact_job, jobs, workers=workers))


def fact_table(facts: Mapping[str, Any]) -> list[tuple[str, str, str]]:
    """The facts beside the paper's, for printing: ``(fact, paper, ours)``.

    Parameters
    ----------
    facts : mapping
        From :func:`collect_facts`.

    Returns
    -------
    list of tuple of str
        One row per fact.
    """
    spread = facts["frequency_spread"]
    falls = facts["amplitude_falls"]
    return [
        (
            "PID NRMSE 0.5 Hz / 2000 nm (Fig. 4)",
            f"{PAPER_PID_NRMSE} %",
            f"{facts['headline_nrmse_percent']:.3g} %",
        ),
        (
            "phase lag of the position (Fig. 4)",
            "significant",
            f"{facts['headline_phase_lag_deg']:.3g} deg",
        ),
        (
            "PID NRMSE falls with amplitude (Fig. 6)",
            "yes",
            f"{sum(falls.values())}/{len(falls)} frequencies",
        ),
        (
            "PID NRMSE max/min over frequency (Fig. 6)",
            "relatively independent",
            ", ".join(f"{a:g} nm {s:.2f}x" for a, s in spread.items()),
        ),
        (
            "PID peak error, linear move (Fig. 8)",
            "almost 2000 nm",
            f"{facts['linear_peak_error_nm']:.4g} nm",
        ),
        (
            "... peak near a reversal (Fig. 8)",
            "yes",
            f"{facts['linear_peak_to_reversal_s']:.2f} s from a start/stop",
        ),
    ]
