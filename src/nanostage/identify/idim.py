"""Inverse-dynamic identification by least squares (IDIM-LS) of mass and friction.

Model (the EMPS benchmark's reference model [1]_):

``tau = M ddq + Fv dq + Fc sign(dq) + offset``

with ``tau`` the drive force, ``dq`` and ``ddq`` velocity and acceleration from the
measured position by a zero-phase low-pass (Butterworth, ``scipy.signal.filtfilt``) and
central differences. Choices, all documented in ``docs/validation.md``:

- cutoff: where the measured acceleration meets the sensor's noise floor
  (:func:`default_cutoff`): the lowest frequency at which the power spectrum of the
  second difference of the position is less than 10 times that of white position noise
  of variance ``R = max(q^2/12, s^2)`` (the observer's rule, from the encoder step ``q``
  or the noise ``s``), at most a quarter of the sample rate. Below it the filter passes
  the acceleration the motion has (friction steps included), above it only noise
  would pass. It is decided from the log alone and lies far above the excitation
  bandwidth (:func:`excitation_bandwidth`), as Gautier's rule asks;
- 4th-order Butterworth run forward and backward (8th-order magnitude, no phase lag);
- samples slower than 1 % of the largest speed are left out: there ``sign(dq)`` is
  decided by noise and the friction is pre-sliding rather than Coulomb; so are the
  first and last ``2 / (fc T)`` samples, where the filter's edge transients distort
  ``ddq``;
- optional decimation: the force and the regressor columns are low-passed by the same
  filter (parallel filtering) and every ``n``-th sample kept.

Standard errors from the LS covariance ``s^2 (X'X)^-1``, ``s^2 = |r|^2 / (n - 4)``; they
assume independent residuals and are optimistic when the residuals are correlated.

References
----------
.. [1] A. Janot, M. Gautier, M. Brunot, "Data set and reference models of EMPS",
   Workshop on Nonlinear System Identification Benchmarks, Eindhoven, 2019.
.. [2] M. Gautier, "Dynamic identification of robots with power model", Proc. IEEE ICRA,
   1997; M. Gautier, P. Poignet, "Extended Kalman filtering and weighted least squares
   dynamic identification of robot", Control Eng. Practice 9, 2001 (filter design).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validate as check
from ..io import Log
from ._log_stats import position_noise_std, position_resolution, resolve_force_constant

PARAMETERS = ("mass_kg", "viscous_n_s_per_m", "coulomb_force_n", "offset_n")
DEFAULT_ORDER = 4
BANDWIDTH_SHARE = 0.99
SNR_AT_CUTOFF = 10.0  # acceleration power over noise power at the cutoff
MAX_CUTOFF_FRACTION = 0.25  # of the sample rate
VELOCITY_THRESHOLD_FRACTION = 0.01
EDGE_CUTOFF_PERIODS = 2.0  # samples dropped at each end: this many periods of the cutoff


def excitation_bandwidth(position: np.ndarray, period: float, share: float = BANDWIDTH_SHARE):
    """Frequency below which ``share`` of the measured velocity's power lies (Hz).

    Welch estimate (Hann windows of up to 4096 samples) of the power spectrum of the
    first difference of the position.

    Parameters
    ----------
    position : array_like
        Position samples (m), at least 16.
    period : float
        Sample time (s).
    share : float
        Share of the power, in (0, 1).

    Returns
    -------
    float
        The bandwidth (Hz).
    """
    from scipy import signal

    x = check.array_1d("position", position, min_length=16)
    T = check.positive("period", period, "s")
    share = check.in_range("share", share, 0.0, 1.0, low_open=True, high_open=True)
    v = np.diff(x) / T
    f, P = signal.welch(v - v.mean(), fs=1.0 / T, nperseg=min(4096, v.size))
    c = np.cumsum(P)
    if c[-1] <= 0:
        return float(f[1])
    return float(f[min(np.searchsorted(c / c[-1], share), f.size - 1)])


def acceleration_snr(position: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Power spectrum of the measured acceleration over that of the position noise.

    The acceleration is the second difference ``(x[k+1] - 2 x[k] + x[k-1]) / T^2``
    (Welch, Hann windows of up to 4096 samples). White position noise of variance ``R``
    gives it the one-sided density ``2 T R (2 sin(pi f T))^4 / T^4``; ``R`` is the
    observer's rule, ``max(q^2/12, s^2)``
    (:func:`~nanostage.identify._log_stats.position_resolution`,
    :func:`~nanostage.identify._log_stats.position_noise_std`). The ratio is smoothed by a
    running median over 7 bins.

    Parameters
    ----------
    position : array_like
        Position samples (m), at least 16.
    period : float
        Sample time (s).

    Returns
    -------
    f : numpy.ndarray
        Frequencies (Hz), from the first non-zero bin.
    snr : numpy.ndarray
        Signal-to-noise power ratio per frequency.
    """
    from scipy import ndimage, signal

    x = check.array_1d("position", position, min_length=16)
    T = check.positive("period", period, "s")
    q = position_resolution(x)
    R = max(q * q / 12.0, position_noise_std(x) ** 2, (1e-12 * float(np.ptp(x))) ** 2, 1e-300)
    a = np.diff(x, 2) / T**2
    f, P = signal.welch(a, fs=1.0 / T, nperseg=min(4096, a.size))
    f, P = f[1:], P[1:]
    noise = 2.0 * T * R * (2.0 * np.sin(np.pi * f * T)) ** 4 / T**4
    return f, ndimage.median_filter(P / noise, size=7, mode="nearest")


def default_cutoff(position: np.ndarray, period: float) -> float:
    """The documented cutoff rule: where the acceleration meets the noise floor (Hz).

    The lowest frequency at which :func:`acceleration_snr` falls below 10, at most a
    quarter of the sample rate.

    Parameters
    ----------
    position : array_like
        Position samples (m).
    period : float
        Sample time (s).

    Returns
    -------
    float
        Cutoff frequency (Hz).
    """
    f, snr = acceleration_snr(position, period)
    cap = MAX_CUTOFF_FRACTION / period
    low = np.flatnonzero((snr < SNR_AT_CUTOFF) & (f <= cap))
    return float(f[low[0]]) if low.size else float(cap)


def zero_phase_derivatives(
    position: np.ndarray, period: float, cutoff_hz: float, order: int = DEFAULT_ORDER
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration by a zero-phase Butterworth and central
    differences.

    Parameters
    ----------
    position : array_like
        Position samples (m), at least ``3 (order + 1) + 1``.
    period : float
        Sample time (s), > 0.
    cutoff_hz : float
        Cutoff of the Butterworth low-pass (Hz), below the Nyquist frequency.
    order : int
        Order of the Butterworth filter, 1 to 8 (applied forward and backward).

    Returns
    -------
    q, dq, ddq : numpy.ndarray
        Filtered position (m), velocity (m/s) and acceleration (m/s^2)
        (``numpy.gradient``: central differences, one-sided at the ends).
    """
    from scipy import signal

    x = check.array_1d("position", position)
    T = check.positive("period", period, "s")
    order = check.integer("order", order, 1, 8)
    nyquist = 0.5 / T
    fc = check.in_range("cutoff_hz", cutoff_hz, 0.0, nyquist, "Hz", low_open=True, high_open=True)
    if x.size <= 3 * (order + 1):
        raise ValueError(
            f"position must hold more than {3 * (order + 1)} samples for the filter, got {x.size}"
        )
    sos = signal.butter(order, fc / nyquist, output="sos")
    q = signal.sosfiltfilt(sos, x)
    dq = np.gradient(q, T)
    ddq = np.gradient(dq, T)
    return q, dq, ddq


@dataclass(frozen=True, eq=False)
class IDIMResult:
    """Mass, viscous and Coulomb friction and force offset of a log, by IDIM-LS.

    Parameters
    ----------
    values : dict of str to float
        ``mass_kg``, ``viscous_n_s_per_m``, ``coulomb_force_n``, ``offset_n``.
    std_errors : dict of str to float
        Their standard errors from the LS covariance.
    covariance : numpy.ndarray
        4x4 covariance in the order of ``values``.
    rms_residual : float
        RMS of ``tau - X theta`` over the samples used (N).
    n_used : int
        Samples in the fit.
    cutoff_hz : float
        Cutoff of the derivative filter (Hz).
    order : int
        Butterworth order.
    velocity_threshold : float
        Speed below which samples were left out (m/s).
    decimate : int
        Decimation factor (1: none).
    time, velocity, acceleration, force, predicted : numpy.ndarray
        Per sample of the full log: time (s), filtered velocity (m/s) and acceleration
        (m/s^2), measured force (N) and the model's force (N).
    used : numpy.ndarray
        Mask of the samples in the fit (before decimation).
    """

    values: dict[str, float]
    std_errors: dict[str, float]
    covariance: np.ndarray
    rms_residual: float
    n_used: int
    cutoff_hz: float
    order: int
    velocity_threshold: float
    decimate: int
    time: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    force: np.ndarray
    predicted: np.ndarray
    used: np.ndarray

    @property
    def mass(self) -> float:
        """Identified mass ``M`` (kg)."""
        return self.values["mass_kg"]

    def to_dict(self) -> dict[str, Any]:
        """Parameters, standard errors and filter settings as plain values.

        Returns
        -------
        dict
            For ``identification.json``.
        """
        return {
            "method": "IDIM-LS: tau = M ddq + Fv dq + Fc sign(dq) + offset",
            "parameters": {
                k: {"value": v, "std_error": self.std_errors[k]} for k, v in self.values.items()
            },
            "rms_residual_n": self.rms_residual,
            "n_samples": self.n_used,
            "filter": {
                "kind": "Butterworth low-pass, zero-phase (sosfiltfilt), central differences",
                "order": self.order,
                "cutoff_hz": self.cutoff_hz,
                "rule": "lowest frequency where the acceleration power spectrum is below "
                f"{SNR_AT_CUTOFF:g} x the position-noise floor, at most fs/"
                f"{1 / MAX_CUTOFF_FRACTION:g}",
            },
            "velocity_threshold_m_s": self.velocity_threshold,
            "decimate": self.decimate,
        }


def idim_ls(
    log: Log,
    *,
    force_constant: float | None = None,
    cutoff_hz: float | None = None,
    order: int = DEFAULT_ORDER,
    velocity_threshold: float | None = None,
    decimate: int = 1,
) -> IDIMResult:
    """Identify ``M``, ``Fv``, ``Fc`` and the offset of ``tau = M ddq + Fv dq + Fc sign(dq)
    + offset`` by least squares.

    Parameters
    ----------
    log : Log
        Measured log (force, or current with ``force_constant``).
    force_constant : float, optional
        Motor force constant (N/A), required for a current log.
    cutoff_hz : float, optional
        Cutoff of the zero-phase derivative filter (Hz); :func:`default_cutoff` if
        omitted.
    order : int
        Butterworth order, 1 to 8.
    velocity_threshold : float, optional
        Samples with ``|dq|`` below it are left out (m/s); 1 % of the largest speed if
        omitted. The first and last ``2 / (cutoff_hz T)`` samples are always left out
        (the filter's edge transients).
    decimate : int
        Keep every ``decimate``-th sample after parallel filtering of the force, 1 to
        100; ``cutoff_hz`` must then be below ``fs / (2 decimate)``.

    Returns
    -------
    IDIMResult
        Parameters with standard errors, residual, and the signals for plots.

    Examples
    --------
    >>> import numpy as np
    >>> from nanostage.io import Log
    >>> from nanostage.identify import idim_ls
    >>> t = np.arange(5000) * 1e-3
    >>> x = 0.1 * np.sin(2 * np.pi * 0.5 * t)
    >>> v = 0.1 * np.pi * np.cos(np.pi * t)
    >>> a = -0.1 * np.pi**2 * np.sin(np.pi * t)
    >>> tau = 10 * a + 5 * v + 2 * np.sign(v) - 0.3
    >>> res = idim_ls(Log(time=t, position=x, force=tau), cutoff_hz=20.0)
    >>> round(res.values["mass_kg"], 1), round(res.values["coulomb_force_n"], 1)
    (10.0, 2.0)
    """
    from scipy import signal

    if not isinstance(log, Log):
        raise ValueError(f"log must be a nanostage.io.Log, got {type(log).__name__}")
    k = resolve_force_constant(log, force_constant)
    T = log.period
    fc = default_cutoff(log.position, T) if cutoff_hz is None else cutoff_hz
    dec = check.integer("decimate", decimate, 1, 100)
    if dec > 1 and fc >= 0.5 / (T * dec):
        raise ValueError(
            f"cutoff_hz must be below fs / (2 decimate) = {0.5 / (T * dec):g} Hz to decimate by "
            f"{dec}, got {fc!r}"
        )
    _, dq, ddq = zero_phase_derivatives(log.position, T, fc, order)
    tau = log.drive * k
    vmax = float(np.abs(dq).max())
    thr = VELOCITY_THRESHOLD_FRACTION * vmax if velocity_threshold is None else velocity_threshold
    thr = check.nonnegative("velocity_threshold", thr, "m/s")
    X = np.column_stack([ddq, dq, np.sign(dq), np.ones_like(dq)])
    y = tau
    used = np.abs(dq) > thr
    edge = min(math.ceil(EDGE_CUTOFF_PERIODS / (fc * T)), dq.size // 4)
    used[:edge] = False
    used[dq.size - edge :] = False
    if dec > 1:
        # parallel filtering: the force and every column through the same low-pass
        sos = signal.butter(order, fc / (0.5 / T), output="sos")
        y = signal.sosfiltfilt(sos, tau)
        X = np.column_stack([ddq, dq, signal.sosfiltfilt(sos, np.sign(dq)), np.ones_like(dq)])
        keep = np.zeros(dq.size, dtype=bool)
        keep[::dec] = True
        used = used & keep
    n = int(used.sum())
    if n <= 4:
        raise ValueError(
            f"only {n} samples move faster than velocity_threshold (--velocity-threshold) "
            f"{thr:g} m/s (the largest speed is {vmax:.4g} m/s); IDIM-LS needs more than 4"
        )
    Xu, yu = X[used], y[used]
    theta, *_ = np.linalg.lstsq(Xu, yu, rcond=None)
    r = yu - Xu @ theta
    s2 = float(r @ r) / (n - 4)
    cov = s2 * np.linalg.pinv(Xu.T @ Xu)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    X_full = np.column_stack([ddq, dq, np.sign(dq), np.ones_like(dq)])
    return IDIMResult(
        values={name: float(v) for name, v in zip(PARAMETERS, theta, strict=True)},
        std_errors={name: float(v) for name, v in zip(PARAMETERS, se, strict=True)},
        covariance=cov,
        rms_residual=math.sqrt(float(np.mean(r**2))),
        n_used=n,
        cutoff_hz=float(fc),
        order=order,
        velocity_threshold=thr,
        decimate=dec,
        time=log.time,
        velocity=dq,
        acceleration=ddq,
        force=tau,
        predicted=X_full @ theta,
        used=used,
    )
