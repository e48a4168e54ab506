"""The cruise phase of the constant-R study: the shortened move, its window, its metrics."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ... import _validate as check
from ...sim import SimulationResult
from ...trajectory import Trajectory, point_to_point
from ..controllers import Controller
from ..paper import data as paper

#: the cruise window: samples with ``|v_ref| > CRUISE_FRACTION * v_max``
CRUISE_FRACTION = 0.95
#: length of the shortened move (m): about 2.7 s at 0.4 mm/s
DEFAULT_DISTANCE_M = 2e-3
#: rest before and after the move (s)
DWELL_S = 0.2


def cruise_move(rate: float, distance: float = DEFAULT_DISTANCE_M) -> Trajectory:
    """The paper's move profile (0.4 mm/s, jerk-limited), one way, shortened.

    Parameters
    ----------
    rate : float
        Sample rate (Hz).
    distance : float
        Move length (m), 1 mm to 0.2 m (from 0.92 mm on it cruises at ``v_max``).

    Returns
    -------
    Trajectory
        ``DWELL_S`` at rest, the move, ``DWELL_S`` at rest.
    """
    d = check.in_range("distance", distance, 1e-3, 0.2, "m")
    return point_to_point(
        d,
        paper.LINEAR_MAX_VELOCITY,
        paper.LINEAR_MAX_ACCELERATION,
        paper.LINEAR_MAX_JERK,
        rate,
        dwell=DWELL_S,
        return_trip=False,
        origin_dwell=DWELL_S,
    )


def dominant_frequency(signal: np.ndarray, rate: float) -> float:
    """Frequency of the largest peak of the Hann-windowed spectrum, DC excluded (Hz).

    Parameters
    ----------
    signal : numpy.ndarray
        Uniformly sampled signal (mean removed here).
    rate : float
        Sample rate (Hz).

    Returns
    -------
    float
        Peak frequency; NaN for fewer than 16 samples.
    """
    x = np.asarray(signal, dtype=np.float64)
    if x.size < 16:
        return math.nan
    spectrum = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(x.size)))
    spectrum[0] = 0.0
    return float(np.fft.rfftfreq(x.size, 1.0 / rate)[np.argmax(spectrum)])


@dataclass(frozen=True)
class CruiseOutcome:
    """Cruise-phase metrics of one run.

    Parameters
    ----------
    label : str
        Condition label.
    controller : Controller
        PID alone, constant R or velocity-scaled R.
    bandwidth_hz : float
        PID crossover used (Hz).
    cruise_rms_nm : float
        RMS of the measured error ``reference - measured_position`` in the cruise (nm).
    cruise_ac_rms_nm : float
        RMS of the true error ``reference - position`` about its cruise mean (nm); the
        mean is mostly the sensor delay's lag ``v tau``, 16 nm on the default stage.
    cruise_pp_nm : float
        Peak-to-peak of the true error in the cruise (nm).
    frequency_hz : float
        Dominant frequency of the true error in the cruise (Hz).
    min_velocity_ratio : float
        Smallest true velocity in the cruise over ``v_max``; <= 0 means the slider
        stopped or reversed (stick-slip).
    nrmse_percent : float
        NRMSE of the whole move (%), the founding paper's eq. (8).
    stable : bool
        The simulator's flag (False: diverged or saturated).
    limit_cycle : bool
        The error kept oscillating over the move (the simulator's verdict), stable or not.
    reason : str
        Why not stable.
    """

    label: str
    controller: Controller
    bandwidth_hz: float
    cruise_rms_nm: float
    cruise_ac_rms_nm: float
    cruise_pp_nm: float
    frequency_hz: float
    min_velocity_ratio: float
    nrmse_percent: float
    stable: bool
    limit_cycle: bool = False
    reason: str = ""


def cruise_window(result: SimulationResult, reference: Trajectory) -> np.ndarray:
    """Samples of ``result`` in the cruise phase, ``|v_ref| > CRUISE_FRACTION v_max``.

    Parameters
    ----------
    result : SimulationResult
        A run of ``reference``.
    reference : Trajectory
        The reference it tracked.

    Returns
    -------
    numpy.ndarray
        Boolean mask over ``result.t``.
    """
    v_ref = reference.at(result.t)[1]
    return np.abs(v_ref) > CRUISE_FRACTION * paper.LINEAR_MAX_VELOCITY


def _measure(label, controller, bandwidth_hz, result, mask, rate) -> CruiseOutcome:
    nan = math.nan
    e_meas = (result.reference - result.measured_position)[mask]
    e_true = (result.reference - result.position)[mask]
    ok = e_true.size > 1
    return CruiseOutcome(
        label=label,
        controller=controller,
        bandwidth_hz=bandwidth_hz,
        cruise_rms_nm=float(np.sqrt(np.mean(e_meas**2))) * 1e9 if ok else nan,
        cruise_ac_rms_nm=float(np.std(e_true)) * 1e9 if ok else nan,
        cruise_pp_nm=float(np.ptp(e_true)) * 1e9 if ok else nan,
        frequency_hz=dominant_frequency(e_true, rate),
        min_velocity_ratio=float(result.velocity[mask].min()) / paper.LINEAR_MAX_VELOCITY
        if ok
        else nan,
        nrmse_percent=result.nrmse() if result.t.size > 1 else nan,
        stable=result.stable,
        limit_cycle=result.limit_cycle,
        reason=result.reason,
    )
