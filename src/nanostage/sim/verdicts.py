"""One-pass metrics and verdicts of a run over its metric window, chunk by chunk.

:class:`RunStats` is fed the reference and the measured position in consecutive chunks
and keeps only sums, extremes and counters, so a run of any length costs the same
memory. Both :func:`~nanostage.simulate` (one chunk) and
:func:`~nanostage.sim.simulate_to` (many) use it, so their verdicts agree exactly.

Metrics, over the samples with ``t >= start`` (``e = reference - measured``):

- NRMSE, the founding paper's eq. (8): ``sqrt(mean(e^2) / var(x_ref)) * 100``; the
  variance merged chunk by chunk (Chan, Golub & LeVeque 1979), equal to ``np.var`` to
  rounding; rms ``sqrt(mean(e^2))``; peak ``max |e|``.

Verdicts:

- **limit cycle**: the error keeps reversing, by more than ``2 h`` peak to trough, in
  the second half of the window (after the transient), at least
  :data:`LIMIT_CYCLE_MIN_REVERSALS` times and more than :data:`LIMIT_CYCLE_PER_REVERSAL`
  times as often as the reference reverses there. ``h`` (:func:`reversal_threshold`) is
  above the sensor's noise and resolution, so noise is not a cycle, and at least 1e-5 of
  the reference's range, so a cycle is one that matters beside the move; a tracking error
  driven by the reference (a friction spike and its recovery at each reversal, two or
  three error reversals) is not a cycle either. Its frequency is half the error's
  reversal rate. A periodic disturbance (force ripple at a steady speed) gives a sustained
  oscillation too and is reported alike: the verdict sees the error, not its cause; a
  cycle slower than 3 times the reference's reversal rate is not told from tracking error.
- **tracking**: the measured position follows the reference: their correlation over the
  window is at least :data:`MIN_CORRELATION` and the measured range is within
  :data:`RANGE_RATIO` of the reference's. For ``y = r + e`` with ``e`` uncorrelated,
  a correlation of 0.9 is an error whose standard deviation is 48 % of the reference's
  (``1 / sqrt(1 + 0.48^2) = 0.9``), an NRMSE near 50 %: past it the position does not
  follow. ``None`` when the reference is constant in the window (nothing to follow).

References
----------
.. [1] T. F. Chan, G. H. Golub, R. J. LeVeque, "Updating formulae and a pairwise
   algorithm for computing sample variances", Stanford CS report STAN-CS-79-773, 1979.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._stats import (
    M_C_RY,
    M_M2_R,
    M_M2_Y,
    M_MEAN_R,
    M_MEAN_Y,
    M_PEAK,
    M_R_HI,
    M_R_LO,
    M_SUM_E2,
    M_Y_HI,
    M_Y_LO,
    N_MOMENTS,
    N_REVERSAL_STATE,
    R_COUNT,
    chunk_moments,
    count_reversals,
)

#: reversals of the error in the second half of the window for a limit cycle (5 cycles)
LIMIT_CYCLE_MIN_REVERSALS = 10
#: ... and more than this many times the reference's reversals there: an error driven by
#: the reference turns a few times per reference reversal (the friction spike, its
#: recovery, an overshoot: at most 3 on the paper's sines, 0.5 to 1.5 Hz, 1 to 10 µm)
LIMIT_CYCLE_PER_REVERSAL = 6
#: hysteresis floor of the reversal detector (m): 1 nm, ten times the default resolution
REVERSAL_FLOOR = 1e-9
#: hysteresis in sensor-noise standard deviations: a 10 sigma swing (2 h) of white
#: noise is a 1e-23 event
REVERSAL_NOISE_SIGMAS = 5.0
#: hysteresis as a fraction of the reference's range: an oscillation of 2e-5 of the move
#: peak to trough (40 nm on a 2 mm move) is one that matters beside it
REVERSAL_RANGE_FRACTION = 1e-5
#: tracking: least correlation of measured position and reference
MIN_CORRELATION = 0.9
#: tracking: measured range / reference range within [1 / RANGE_RATIO, RANGE_RATIO]
RANGE_RATIO = 2.0


def reversal_threshold(
    sensor_noise: float, sensor_resolution: float, reference_range: float
) -> float:
    """Hysteresis ``h`` (m) of the limit-cycle detector for a sensor and a reference.

    Parameters
    ----------
    sensor_noise : float
        Standard deviation of the sensor noise (m).
    sensor_resolution : float
        Sensor resolution (m).
    reference_range : float
        Peak-to-peak range of the reference over the run (m).

    Returns
    -------
    float
        ``max(1 nm, 5 sensor_noise + sensor_resolution, 1e-5 reference_range)``.
    """
    return max(
        REVERSAL_FLOOR,
        REVERSAL_NOISE_SIGMAS * sensor_noise + sensor_resolution,
        REVERSAL_RANGE_FRACTION * reference_range,
    )


@dataclass(frozen=True)
class Verdicts:
    """Metrics and verdicts of a run over its metric window.

    Parameters
    ----------
    start : float
        Start of the window (s).
    samples : int
        Samples in the window.
    nrmse_percent : float or None
        NRMSE (%), paper eq. (8); None when the reference is constant in the window.
    rms_error : float
        RMS error (m).
    peak_error : float
        Peak absolute error (m).
    limit_cycle : bool
        A sustained oscillation of the error (see the module docstring).
    limit_cycle_hz : float
        Its frequency (Hz): half the error's reversal rate in the second half of the
        window; NaN without a limit cycle.
    error_reversals : int
        Reversals of the error in the second half of the window.
    reference_reversals : int
        Reversals of the reference there.
    tracking : bool or None
        The measured position follows the reference (None: constant reference).
    correlation : float
        Correlation of measured position and reference (NaN if either is constant).
    range_ratio : float
        Measured range / reference range (NaN for a constant reference).
    threshold : float
        Hysteresis ``h`` of the reversal detector (m).
    """

    start: float
    samples: int
    nrmse_percent: float | None
    rms_error: float
    peak_error: float
    limit_cycle: bool
    limit_cycle_hz: float
    error_reversals: int
    reference_reversals: int
    tracking: bool | None
    correlation: float
    range_ratio: float
    threshold: float


class RunStats:
    """Accumulate metrics and verdicts over ``t >= start``, chunk by chunk.

    Parameters
    ----------
    start : float
        Start of the metric window (s).
    n_planned : int
        Samples the run is planned to have (the window's halves are set from it).
    period : float
        Control period (s); sample ``k`` is at ``k * period``.
    threshold : float
        Hysteresis ``h`` of the reversal detector (m).
    """

    def __init__(self, start: float, n_planned: int, period: float, threshold: float) -> None:
        self.start = float(start)
        self.period = float(period)
        self.threshold = float(threshold)
        # the first sample in the window, k * period >= start, decided by the float grid
        first = min(n_planned, max(0, math.ceil(self.start / self.period)))
        while first > 0 and (first - 1) * self.period >= self.start:
            first -= 1
        while first < n_planned and first * self.period < self.start:
            first += 1
        self.k_mid = first + (n_planned - first) // 2
        self.mid_time = self.k_mid * self.period
        self.end_time = n_planned * self.period
        self.n = 0
        self.mean_r = self.mean_y = 0.0
        self.m2_r = self.m2_y = self.c_ry = 0.0
        self.sum_e2 = 0.0
        self.peak = 0.0
        self.r_lo = self.y_lo = math.inf
        self.r_hi = self.y_hi = -math.inf
        self._moments = np.zeros(N_MOMENTS)
        self.err_state = np.zeros(N_REVERSAL_STATE)
        self.ref_state = np.zeros(N_REVERSAL_STATE)
        self.err_before_mid = 0.0
        self.ref_before_mid = 0.0
        self.last_k = -1

    def add(self, k0: int, reference: np.ndarray, measured: np.ndarray) -> None:
        """Add the samples ``k0, k0 + 1, ...`` of a chunk.

        Parameters
        ----------
        k0 : int
            Index of the chunk's first sample in the run.
        reference, measured : numpy.ndarray
            The chunk's reference and measured position (m).
        """
        k = np.arange(k0, k0 + reference.size)
        inside = k * self.period >= self.start
        r = reference[inside]
        y = measured[inside]
        kk = k[inside]
        if r.size == 0:
            return
        self.last_k = int(kk[-1])
        e = r - y
        m = self._moments
        chunk_moments(r, y, m)
        # merge the chunk's moments into the running ones (Chan et al.)
        nb = r.size
        mr, my = m[M_MEAN_R], m[M_MEAN_Y]
        na = self.n
        n = na + nb
        delta_r, delta_y = mr - self.mean_r, my - self.mean_y
        self.m2_r += m[M_M2_R] + delta_r * delta_r * na * nb / n
        self.m2_y += m[M_M2_Y] + delta_y * delta_y * na * nb / n
        self.c_ry += m[M_C_RY] + delta_r * delta_y * na * nb / n
        self.mean_r += delta_r * nb / n
        self.mean_y += delta_y * nb / n
        self.n = n
        self.sum_e2 += m[M_SUM_E2]
        self.peak = max(self.peak, m[M_PEAK])
        self.r_lo, self.r_hi = min(self.r_lo, m[M_R_LO]), max(self.r_hi, m[M_R_HI])
        self.y_lo, self.y_hi = min(self.y_lo, m[M_Y_LO]), max(self.y_hi, m[M_Y_HI])
        # reversals, the count at the window's midpoint remembered
        split = int(np.searchsorted(kk, self.k_mid, side="left"))
        for lo, hi in ((0, split), (split, r.size)):
            if hi > lo:
                count_reversals(np.ascontiguousarray(e[lo:hi]), self.threshold, self.err_state)
                count_reversals(np.ascontiguousarray(r[lo:hi]), self.threshold, self.ref_state)
            if hi == split and kk[0] < self.k_mid:
                self.err_before_mid = self.err_state[R_COUNT]
                self.ref_before_mid = self.ref_state[R_COUNT]

    def result(self) -> Verdicts:
        """The metrics and verdicts of what was added.

        Returns
        -------
        Verdicts
            Over the window; NaN metrics for an empty window.
        """
        n = self.n
        nan = math.nan
        if n == 0:
            return Verdicts(
                self.start, 0, None, nan, nan, False, nan, 0, 0, None, nan, nan, self.threshold
            )
        var_r = self.m2_r / n
        nrmse = math.sqrt(self.sum_e2 / n / var_r) * 100.0 if var_r > 0.0 else None
        err_late = int(self.err_state[R_COUNT] - self.err_before_mid)
        ref_late = int(self.ref_state[R_COUNT] - self.ref_before_mid)
        # the second half as run: to the planned end, or to where the run stopped
        late_span = (self.last_k + 1) * self.period - self.mid_time
        cycle = (
            self.last_k >= self.k_mid
            and err_late >= LIMIT_CYCLE_MIN_REVERSALS
            and err_late > LIMIT_CYCLE_PER_REVERSAL * ref_late
        )
        cycle_hz = err_late / (2.0 * late_span) if cycle and late_span > 0 else nan
        r_range, y_range = self.r_hi - self.r_lo, self.y_hi - self.y_lo
        if r_range > 0.0:
            corr = (
                self.c_ry / math.sqrt(self.m2_r * self.m2_y)
                if self.m2_y > 0.0 and self.m2_r > 0.0
                else 0.0
            )
            ratio = y_range / r_range
            tracking = corr >= MIN_CORRELATION and 1.0 / RANGE_RATIO <= ratio <= RANGE_RATIO
        else:
            corr, ratio, tracking = nan, nan, None
        return Verdicts(
            start=self.start,
            samples=n,
            nrmse_percent=nrmse,
            rms_error=math.sqrt(self.sum_e2 / n),
            peak_error=self.peak,
            limit_cycle=bool(cycle),
            limit_cycle_hz=cycle_hz,
            error_reversals=err_late,
            reference_reversals=ref_late,
            tracking=None if tracking is None else bool(tracking),
            correlation=float(corr),
            range_ratio=float(ratio),
            threshold=self.threshold,
        )


def verdicts_of(
    t: np.ndarray,
    reference: np.ndarray,
    measured: np.ndarray,
    start: float,
    period: float,
    threshold: float,
    n_planned: int | None = None,
) -> Verdicts:
    """Metrics and verdicts of whole arrays (one chunk of :class:`RunStats`).

    Parameters
    ----------
    t : numpy.ndarray
        Sample times ``k * period`` (s).
    reference, measured : numpy.ndarray
        Reference and measured position (m).
    start : float
        Start of the window (s).
    period : float
        Control period (s).
    threshold : float
        Hysteresis of the reversal detector (m).
    n_planned : int, optional
        Planned samples (the run's length if omitted).

    Returns
    -------
    Verdicts
        As :meth:`RunStats.result`.
    """
    stats = RunStats(start, t.size if n_planned is None else n_planned, period, threshold)
    stats.add(0, reference, measured)
    return stats.result()
