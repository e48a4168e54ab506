"""The sampled reference trajectory and the time grid shared by its generators."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .. import _validate as check

#: Largest number of samples a generator will allocate: 5 float64 arrays of 32 MB each
#: (and about as much again while they are computed), so a trajectory stays well inside
#: a 500 MB run. ``simulate`` evaluates the exact closed form (``Trajectory.at``) at the
#: control instants, so a long reference sampled at a lower rate simulates the same.
MAX_SAMPLES = 4_000_000
#: physical range of a length, a speed, an acceleration and a jerk (SI): a picometre
#: (below any interferometer's resolution) up to a kilometre; outside it the double-S
#: arithmetic over- or underflows (a 1e-309 m/s^3 jerk squared is 0)
LENGTH_RANGE = (1e-12, 1e3)
VELOCITY_RANGE = (1e-12, 1e3)
ACCELERATION_RANGE = (1e-12, 1e6)
JERK_RANGE = (1e-12, 1e9)


def physical(name: str, value: float, bounds: tuple[float, float], unit: str) -> float:
    """``value`` (already checked > 0) within ``bounds``, or a ValueError naming it."""
    low, high = bounds
    if not low <= value <= high:
        raise ValueError(
            f"{name} must be in [{low:g}, {high:g}] {unit} (a physical range), got {value!r}"
        )
    return value


_SIGNALS = ("t", "position", "velocity", "acceleration", "jerk")


def check_sample_count(name: str, n: float, duration: float, rate: float) -> None:
    """Refuse sample counts above :data:`MAX_SAMPLES` before anything is allocated."""
    if not n <= MAX_SAMPLES:  # also catches inf and NaN
        raise ValueError(
            f"{name} would need {n:.6g} samples ({duration:.6g} s at {rate:.6g} Hz); "
            f"at most {MAX_SAMPLES:.0e} are allowed: lower the rate or the duration "
            "(simulate evaluates the exact closed form at the control instants, so a "
            "reference at a lower rate simulates the same)"
        )


def end_inclusive_count(duration: float, rate: float, name: str) -> int:
    """Smallest ``n`` such that the grid ``k / rate``, ``k < n``, reaches ``duration``."""
    check_sample_count(name, duration * rate + 1.0, duration, rate)
    return grid_count(duration, rate)


def grid_count(duration: float, rate: float) -> int:
    """:func:`end_inclusive_count` without the sample cap (nothing is allocated)."""
    n = math.ceil(duration * rate) + 1
    # the float grid decides: t[-1] = (n - 1) / rate >= duration, t[-2] < duration
    while (n - 1) / rate < duration:
        n += 1
    while n > 2 and (n - 2) / rate >= duration:
        n -= 1
    return n


def time_grid(n: int, rate: float) -> np.ndarray:
    """``t_k = k / rate`` for ``k = 0 .. n - 1`` (each value correctly rounded)."""
    return np.arange(n, dtype=np.float64) / rate


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A sampled reference: position and its first three derivatives on a uniform grid.

    All signals are in SI units and sampled at ``t_k = k / rate``. The generators
    :func:`~nanostage.trajectory.sine` and :func:`~nanostage.trajectory.point_to_point`
    build these; any consistent arrays may be wrapped too.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times (s), 1-D, finite, strictly increasing.
    position : numpy.ndarray
        Reference position (m), same length as ``t``.
    velocity : numpy.ndarray
        Reference velocity (m/s), same length as ``t``.
    acceleration : numpy.ndarray
        Reference acceleration (m/s^2), same length as ``t``.
    jerk : numpy.ndarray
        Reference jerk (m/s^3), same length as ``t``. For jerk-limited moves it is
        piecewise constant and right-continuous: a sample falling exactly on a switching
        instant carries the jerk of the segment that starts there.
    duration : float
        Duration of the reference (s), > 0. For a point-to-point move the exact motion
        time including rests (the last sample, at ``t[-1] >= duration``, is at rest); for
        a sine ``n / rate``, the span of the half-open sampled interval.
    rate : float
        Sampling rate (Hz), > 0.
    evaluator : callable, optional
        ``evaluator(t) -> (position, velocity, acceleration, jerk)``, the generator's exact
        closed form for any times ``t`` (s); used by :meth:`at`. Left out of the repr
        and of comparisons.

    Raises
    ------
    ValueError
        If a signal is not a finite 1-D array of the length of ``t``, ``t`` is not
        strictly increasing, or ``duration`` or ``rate`` is not > 0.

    Examples
    --------
    >>> from nanostage.trajectory import sine
    >>> ref = sine(amplitude=1e-6, frequency=1.0, duration=2.0, rate=1000.0)
    >>> ref.t.size, ref.duration
    (2000, 2.0)
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    duration: float
    rate: float
    evaluator: Callable[[np.ndarray], tuple[np.ndarray, ...]] | None = field(
        default=None, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        arrays = {name: check.array_1d(name, getattr(self, name)) for name in _SIGNALS}
        n = arrays["t"].size
        for name in _SIGNALS[1:]:
            if arrays[name].size != n:
                raise ValueError(f"{name} must have the length of t ({n}), got {arrays[name].size}")
        if n > 1 and not np.all(np.diff(arrays["t"]) > 0.0):
            k = int(np.flatnonzero(np.diff(arrays["t"]) <= 0.0)[0])
            raise ValueError(
                f"t must be strictly increasing, got t[{k}] = {arrays['t'][k]!r} "
                f">= t[{k + 1}] = {arrays['t'][k + 1]!r}"
            )
        for name, value in arrays.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, "duration", check.positive("duration", self.duration, "s"))
        object.__setattr__(self, "rate", check.positive("rate", self.rate, "Hz"))
        if self.evaluator is not None and not callable(self.evaluator):
            raise ValueError(
                f"evaluator must be callable or None, got {type(self.evaluator).__name__}"
            )

    def __len__(self) -> int:
        return int(self.t.size)

    def at(self, time: np.ndarray | float) -> tuple[np.ndarray, ...]:
        """Exact reference state at arbitrary times.

        Uses the generator's closed form (``evaluator``) when there is one, otherwise
        linear interpolation between samples (held constant outside ``t``).

        Parameters
        ----------
        time : float or array_like
            Times (s), finite. A point-to-point move is at rest outside its motion; a
            sine continues its formula.

        Returns
        -------
        tuple of numpy.ndarray
            ``(position, velocity, acceleration, jerk)`` in m, m/s, m/s^2, m/s^3, each
            of the shape of ``time``.

        Examples
        --------
        >>> from nanostage.trajectory import point_to_point
        >>> move = point_to_point(1e-3, 1e-3, 1e-2, 1e-1, rate=1000.0)
        >>> x, v, a, j = move.at(move.duration)
        >>> float(x), float(v)
        (0.001, 0.0)
        """
        t = np.asarray(time, dtype=np.float64)
        flat = check.array_1d("time", t.ravel())
        if self.evaluator is not None:
            out = self.evaluator(flat)
        else:
            out = tuple(np.interp(flat, self.t, getattr(self, name)) for name in _SIGNALS[1:])
        return tuple(np.reshape(o, t.shape) for o in out)

    def plot(self, axes=None):
        """Position, velocity, acceleration and jerk over time.

        Plotting only: nothing is computed beyond the stored samples.

        Parameters
        ----------
        axes : sequence of matplotlib.axes.Axes, optional
            Four axes to draw into; a new figure with four stacked axes if omitted.

        Returns
        -------
        matplotlib.figure.Figure
            The figure holding the axes.
        """
        import matplotlib.pyplot as plt

        if axes is None:
            fig, axes = plt.subplots(4, 1, sharex=True, figsize=(7, 7))
        else:
            if len(axes) != 4:
                raise ValueError(f"axes must hold 4 axes, got {len(axes)}")
            fig = axes[0].figure
        labels = (
            ("position", "position (m)"),
            ("velocity", "velocity (m/s)"),
            ("acceleration", "acceleration (m/s²)"),
            ("jerk", "jerk (m/s³)"),
        )
        for ax, (name, label) in zip(axes, labels, strict=True):
            ax.plot(self.t, getattr(self, name))
            ax.set_ylabel(label)
        axes[-1].set_xlabel("time (s)")
        return fig
