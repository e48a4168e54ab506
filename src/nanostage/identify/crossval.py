"""Cross-validation of an identified model on another log, by inverse dynamics.

Simulating the identified mass and friction open loop, driven by the measured force of
the second log, drifts away from the measured position within seconds (any force error
integrates twice), and the position controller that kept the real stage on its path is
not part of the model. The EMPS benchmark [1]_ therefore validates the inverse dynamic
model: the identified model is driven by the measured motion of the second log
(position filtered as for identification, velocity and acceleration by central
differences) and predicts the drive force,

``tau_hat = M ddq + F_model(dq) + offset``,

with the friction model simulated through :func:`nanostage.friction.response` (its
internal state, e.g. LuGre's bristles, follows the measured velocity). The prediction is
compared with the measured force, leaving out the filter's edge transients (the first
and last ``2 / (fc T)`` samples).

References
----------
.. [1] A. Janot, M. Gautier, M. Brunot, "Data set and reference models of EMPS",
   Workshop on Nonlinear System Identification Benchmarks, Eindhoven, 2019.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..friction import FrictionModel, response
from ..io import Log
from ._log_stats import resolve_force_constant
from .idim import DEFAULT_ORDER, EDGE_CUTOFF_PERIODS, zero_phase_derivatives


@dataclass(frozen=True, eq=False)
class Validation:
    """Force predicted by an identified model from a log's motion, against the measurement.

    Parameters
    ----------
    model : str
        Name of the friction model.
    source : str
        The validation log.
    time, measured, predicted : numpy.ndarray
        Time (s), measured and predicted drive force (N).
    measured_filtered : numpy.ndarray
        The measured force through the derivative filter (zero-phase low-pass): the part
        of the force the motion can explain, without the drive's high-frequency noise.
    """

    model: str
    source: str
    time: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray
    measured_filtered: np.ndarray

    @property
    def rms_error(self) -> float:
        """RMS of ``measured - predicted`` (N)."""
        return math.sqrt(float(np.mean((self.measured - self.predicted) ** 2)))

    @property
    def relative_error(self) -> float:
        """``|tau - tau_hat| / |tau|`` (2-norms), the benchmark's relative error."""
        return float(np.linalg.norm(self.measured - self.predicted) / np.linalg.norm(self.measured))

    @property
    def fit_percent(self) -> float:
        """``100 (1 - |tau - tau_hat| / |tau - mean(tau)|)`` (the NRMSE fit, %)."""
        centred = np.linalg.norm(self.measured - self.measured.mean())
        return float(100.0 * (1.0 - np.linalg.norm(self.measured - self.predicted) / centred))

    @property
    def rms_error_filtered(self) -> float:
        """RMS of ``measured_filtered - predicted`` (N)."""
        return math.sqrt(float(np.mean((self.measured_filtered - self.predicted) ** 2)))

    def to_dict(self) -> dict[str, Any]:
        """The error figures as plain values.

        Returns
        -------
        dict
            RMS error (N), relative error, fit (%), sample count and log.
        """
        return {
            "log": self.source,
            "n_samples": int(self.time.size),
            "rms_error_n": self.rms_error,
            "relative_error": self.relative_error,
            "fit_percent": self.fit_percent,
            "rms_error_vs_filtered_force_n": self.rms_error_filtered,
        }


def inverse_dynamics(
    log: Log,
    mass: float,
    friction: FrictionModel,
    offset: float,
    cutoff_hz: float,
    *,
    force_constant: float | None = None,
    order: int = DEFAULT_ORDER,
    name: str = "",
) -> Validation:
    """Predict the drive force of ``log`` from its motion with an identified model.

    Parameters
    ----------
    log : Log
        The validation log (not the one identified on).
    mass : float
        Identified mass (kg).
    friction : FrictionModel
        Identified friction model.
    offset : float
        Identified force offset (N).
    cutoff_hz : float
        Cutoff of the derivative filter (Hz): the identification's.
    force_constant : float, optional
        Force constant (N/A) for a current log.
    order : int
        Butterworth order of the derivative filter.
    name : str
        Model name for the report.

    Returns
    -------
    Validation
        Measured and predicted force with error figures.
    """
    from scipy import signal

    k = resolve_force_constant(log, force_constant)
    _, dq, ddq = zero_phase_derivatives(log.position, log.period, cutoff_hz, order)
    tau = log.drive * k
    sos = signal.butter(order, cutoff_hz * 2 * log.period, output="sos")
    # velocity[k] held over step k: the friction response is the model's force there
    fr = response(friction, dq, log.period)
    predicted = mass * ddq + fr + offset
    # the filter's edge transients are left out, as in the identification
    edge = min(math.ceil(EDGE_CUTOFF_PERIODS / (cutoff_hz * log.period)), tau.size // 4)
    keep = slice(edge, tau.size - edge)
    return Validation(
        model=name or type(friction).__name__,
        source=log.source,
        time=log.time[keep],
        measured=tau[keep],
        predicted=predicted[keep],
        measured_filtered=signal.sosfiltfilt(sos, tau)[keep],
    )
