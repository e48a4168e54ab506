"""Sinusoidal reference with analytic derivatives."""

from __future__ import annotations

import math
from functools import partial

import numpy as np

from .. import _validate as check
from ._trajectory import LENGTH_RANGE, Trajectory, check_sample_count, physical, time_grid


def _sine_state(
    amplitude: float, frequency: float, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    w = 2.0 * math.pi * frequency
    s = np.sin(w * t)
    c = np.cos(w * t)
    # x = a sin(wt), v = a w cos(wt), acc = -a w^2 sin(wt), jerk = -a w^3 cos(wt)
    return amplitude * s, (amplitude * w) * c, (-amplitude * w * w) * s, (-amplitude * w**3) * c


def sine(amplitude: float, frequency: float, duration: float, rate: float) -> Trajectory:
    """Sinusoidal reference ``x = a sin(2 pi f t)`` with its analytic derivatives.

    Velocity ``a w cos(w t)``, acceleration ``-a w^2 sin(w t)`` and jerk
    ``-a w^3 cos(w t)`` with ``w = 2 pi f`` are evaluated in closed form, not
    differentiated numerically. The reference starts at 0 with velocity ``a w``: a
    plant starting at rest sees a velocity step at ``t = 0``. The founding paper tracks
    ``f`` in {0.5, 1, 1.5} Hz and ``a`` from 1000 to 10000 nm (1e-6 to 1e-5 m).

    Sampling is half-open: ``n = round(duration * rate)`` samples at ``t_k = k / rate``,
    ``k = 0 .. n - 1``, covering ``[0, n / rate)`` without the end point, so a whole
    number of periods holds each phase once (as periodic metrics and spectra expect).
    The returned ``duration`` is ``n / rate``, the requested one when
    ``duration * rate`` is an integer.

    Parameters
    ----------
    amplitude : float
        Amplitude ``a`` (m), in [1e-12, 1e3] (a picometre to a kilometre).
    frequency : float
        Frequency ``f`` (Hz), in ``(0, rate / 2)`` (below the Nyquist frequency).
    duration : float
        Requested duration (s), > 0; ``round(duration * rate)`` must be >= 2.
    rate : float
        Sampling rate (Hz), > 0.

    Returns
    -------
    Trajectory
        The sampled sine; ``evaluator`` gives the closed form at any time.

    Raises
    ------
    ValueError
        If an argument is out of range, or the sample count is below 2 or above
        :data:`~nanostage.trajectory.MAX_SAMPLES` (4e6).

    Examples
    --------
    >>> from nanostage.trajectory import sine
    >>> ref = sine(amplitude=5e-6, frequency=0.5, duration=4.0, rate=1000.0)
    >>> ref.t.size, round(float(ref.velocity[0]), 12)  # a 2 pi f
    (4000, 1.5707963e-05)
    """
    rate = check.positive("rate", rate, "Hz")
    amplitude = physical(
        "amplitude", check.positive("amplitude", amplitude, "m"), LENGTH_RANGE, "m"
    )
    frequency = check.in_range(
        "frequency", frequency, 0.0, rate / 2.0, "Hz", low_open=True, high_open=True
    )
    duration = check.positive("duration", duration, "s")
    check_sample_count("sine", duration * rate, duration, rate)
    n = round(duration * rate)
    if n < 2:
        raise ValueError(
            f"duration must give at least 2 samples at rate = {rate!r} Hz "
            f"(round(duration * rate) >= 2), got duration = {duration!r} s"
        )
    t = time_grid(n, rate)
    evaluator = partial(_sine_state, amplitude, frequency)
    x, v, a, j = evaluator(t)
    return Trajectory(t, x, v, a, j, duration=n / rate, rate=rate, evaluator=evaluator)
