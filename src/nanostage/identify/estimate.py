"""Friction as the stage has it: the Kalman observer and the RTS smoother over a measured log.

:func:`estimate` runs the friction observer of the closed loop
(:class:`~nanostage.compensators.KalmanFrictionObserver`, the same compiled step) over a
:class:`~nanostage.io.Log` and, offline, the Rauch-Tung-Striebel smoother over the same
model (:func:`~nanostage.identify.smoother.rts_smoother`), and returns the per-sample
signals as a :class:`FrictionEstimate`. Without a tuning given it takes the default that
:func:`~nanostage.identify.observer_tuning.tune_observer` derives from the log (the rule of
``docs/validation.md``).
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validate as check
from ..compensators.config import ObserverConfig
from ..io import Log, atomic_write_text
from ._log_stats import resolve_force_constant
from .observer_tuning import ObserverTuning, observer_for_log, tune_observer
from .smoother import SmootherResult, rts_smoother


@dataclass(frozen=True, eq=False)
class FrictionEstimate:
    """Velocity and friction per sample of a log, from the observer and the smoother.

    Friction here is every force the drive spends beyond ``m a``: the guides' friction,
    a force offset, viscous drag and any other unmodelled force, ``F = k u - m a``.

    Parameters
    ----------
    log : Log
        The log the estimate is of.
    mass : float
        Mass used by the observer (kg).
    force_constant : float
        Force per drive unit used (N/A; 1 for a force log).
    config : ObserverConfig
        The observer tuning used.
    result : SmootherResult
        Filtered and smoothed states with their standard deviations.
    tuning : ObserverTuning, optional
        How the tuning was derived, when it was (no ``observer_config`` given).
    """

    log: Log
    mass: float
    force_constant: float
    config: ObserverConfig
    result: SmootherResult
    tuning: ObserverTuning | None = None

    # -- named signals (SI) ----------------------------------------------------------
    @property
    def time(self) -> np.ndarray:
        """Sample times (s)."""
        return self.log.time

    @property
    def applied_force(self) -> np.ndarray:
        """Drive force ``k u`` (N)."""
        return self.log.drive * self.force_constant

    @property
    def velocity_filtered(self) -> np.ndarray:
        """Observer (causal) velocity estimate (m/s)."""
        return self.result.filtered[:, 1]

    @property
    def friction_filtered(self) -> np.ndarray:
        """Observer (causal) friction estimate (N): what the closed loop feeds forward."""
        return self.result.filtered[:, 2]

    @property
    def velocity_smoothed(self) -> np.ndarray:
        """RTS smoothed velocity (m/s)."""
        return self.result.smoothed[:, 1]

    @property
    def friction_smoothed(self) -> np.ndarray:
        """RTS smoothed friction (N)."""
        return self.result.smoothed[:, 2]

    @property
    def friction_filtered_std(self) -> np.ndarray:
        """Standard deviation of the filtered friction (N)."""
        return self.result.filtered_std[:, 2]

    @property
    def friction_smoothed_std(self) -> np.ndarray:
        """Standard deviation of the smoothed friction (N)."""
        return self.result.smoothed_std[:, 2]

    @property
    def velocity_smoothed_std(self) -> np.ndarray:
        """Standard deviation of the smoothed velocity (m/s)."""
        return self.result.smoothed_std[:, 1]

    COLUMNS = (
        ("t_s", "time"),
        ("position_m", None),
        ("applied_force_n", "applied_force"),
        ("velocity_filtered_m_s", "velocity_filtered"),
        ("friction_filtered_n", "friction_filtered"),
        ("friction_filtered_std_n", "friction_filtered_std"),
        ("velocity_smoothed_m_s", "velocity_smoothed"),
        ("velocity_smoothed_std_m_s", "velocity_smoothed_std"),
        ("friction_smoothed_n", "friction_smoothed"),
        ("friction_smoothed_std_n", "friction_smoothed_std"),
    )

    def columns(self) -> dict[str, np.ndarray]:
        """The per-sample signals by CSV column name (unit in the name).

        Returns
        -------
        dict of str to numpy.ndarray
            In the order of ``estimate.csv``.
        """
        return {
            name: self.log.position if attr is None else getattr(self, attr)
            for name, attr in self.COLUMNS
        }

    def to_frame(self):
        """The signals as a ``pandas.DataFrame`` (needs pandas).

        Returns
        -------
        pandas.DataFrame
            One row per sample, the columns of :meth:`columns`.
        """
        import pandas as pd

        return pd.DataFrame(self.columns())

    def csv_text(self) -> str:
        """``estimate.csv`` as text: a header row, then one row per sample.

        Returns
        -------
        str
            Comma-separated values, 10 significant digits.
        """
        cols = self.columns()
        buf = io.StringIO()
        np.savetxt(
            buf,
            np.column_stack(list(cols.values())),
            delimiter=",",
            header=",".join(cols),
            comments="",
            fmt="%.10g",
        )
        return buf.getvalue()

    def write_csv(self, path) -> None:
        """Write :meth:`csv_text` atomically to ``path``.

        Parameters
        ----------
        path : str or os.PathLike
            Destination file.
        """
        atomic_write_text(path, self.csv_text())

    # -- derived views ---------------------------------------------------------------
    def reversals(self, threshold: float | None = None) -> np.ndarray:
        """Sample indices where the smoothed velocity reverses.

        A reversal is a change of direction between two motions faster than
        ``threshold``; its index is the last sample before the velocity changes sign.
        Stops without reversal are not counted.

        Parameters
        ----------
        threshold : float, optional
            Speed (m/s) that counts as motion; by default 3 times the median standard
            deviation of the smoothed velocity, and at least 1e-3 of the largest speed.

        Returns
        -------
        numpy.ndarray
            Indices (int).
        """
        v = self.velocity_smoothed
        if threshold is None:
            threshold = max(
                3.0 * float(np.median(self.velocity_smoothed_std)), 1e-3 * float(np.abs(v).max())
            )
        thr = check.nonnegative("threshold", threshold, "m/s")
        moving = np.flatnonzero(np.abs(v) > thr)
        if moving.size < 2:
            return np.zeros(0, dtype=np.int64)
        s = np.sign(v[moving])
        change = np.flatnonzero(s[1:] != s[:-1])
        out = []
        for c in change:
            a, b = moving[c], moving[c + 1]
            seg = v[a : b + 1]
            # last sample with the old sign
            k = int(np.flatnonzero(np.sign(seg) == s[c])[-1])
            out.append(a + k)
        return np.array(out, dtype=np.int64)

    def constant_velocity(self, acceleration_fraction: float = 0.05) -> np.ndarray:
        """Mask of the samples in constant-velocity motion.

        Smoothed velocity above 5 % of the largest speed and the acceleration (central
        difference of the smoothed velocity, over 21 samples) below
        ``acceleration_fraction`` of the largest one.

        Parameters
        ----------
        acceleration_fraction : float
            Share of the largest acceleration below which the motion counts as steady.

        Returns
        -------
        numpy.ndarray
            Boolean mask.
        """
        frac = check.in_range("acceleration_fraction", acceleration_fraction, 0.0, 1.0)
        v = self.velocity_smoothed
        k = min(10, max(1, (v.size - 1) // 2))
        a = np.zeros_like(v)
        a[k:-k] = (v[2 * k :] - v[: -2 * k]) / (2 * k * self.log.period)
        amax = float(np.abs(a).max()) or 1.0
        vmax = float(np.abs(v).max()) or 1.0
        mask = (np.abs(a) <= frac * amax) & (np.abs(v) >= 0.05 * vmax)
        mask[:k] = False
        mask[-k:] = False
        return mask

    def summary(self) -> dict[str, Any]:
        """Key figures of the estimate as plain values.

        Returns
        -------
        dict
            Mass, force constant, observer tuning (and its derivation), sample count,
            RMS of the two friction estimates, reversal count.
        """
        out: dict[str, Any] = {
            "log": self.log.source,
            "n_samples": self.log.n_samples,
            "period_s": self.log.period,
            "mass_kg": self.mass,
            "force_constant_n_per_unit": self.force_constant,
            "input": self.log.input_kind,
            "observer": self.config.to_dict()["observer"],
            "friction_filtered_rms_n": float(np.sqrt(np.mean(self.friction_filtered**2))),
            "friction_smoothed_rms_n": float(np.sqrt(np.mean(self.friction_smoothed**2))),
            "friction_smoothed_std_median_n": float(np.median(self.friction_smoothed_std)),
            "reversals": int(self.reversals().size),
        }
        if self.tuning is not None:
            out["tuning"] = self.tuning.to_dict()
        return out

    def summary_json(self) -> str:
        """:meth:`summary` as indented JSON text.

        Returns
        -------
        str
            JSON with a trailing newline.
        """
        return json.dumps(self.summary(), indent=2) + "\n"

    def plot(self):
        """Friction over time, versus velocity and versus displacement at reversals.

        Returns
        -------
        matplotlib.figure.Figure
            Three panels (see :mod:`nanostage.identify.figures`).
        """
        from .figures import plot_estimate

        return plot_estimate(self)


def estimate(
    log: Log,
    mass: float,
    force_constant: float | None = None,
    observer_config: ObserverConfig | None = None,
) -> FrictionEstimate:
    """Estimate velocity and friction over a measured log, causally and smoothed.

    Runs the friction observer (the closed loop's compiled filter) over the log and the
    Rauch-Tung-Striebel smoother over the same model. Input ``k u`` (the log's force, or
    its current times ``force_constant``), measurement the position.

    Parameters
    ----------
    log : Log
        The measured log.
    mass : float
        Moving mass (kg), > 0.
    force_constant : float, optional
        Motor force constant (N/A), required for a current log; a force log uses 1.
    observer_config : ObserverConfig, optional
        Observer tuning (``observer.toml``); derived from the log by
        :func:`tune_observer` if omitted.

    Returns
    -------
    FrictionEstimate
        Per-sample velocity and friction, filtered and smoothed, with standard deviations.

    Examples
    --------
    >>> import numpy as np
    >>> from nanostage import estimate
    >>> from nanostage.io import Log
    >>> t = np.arange(2000) * 1e-3
    >>> x = 0.01 * np.sin(2 * np.pi * t)
    >>> a = -0.01 * (2 * np.pi) ** 2 * np.sin(2 * np.pi * t)
    >>> log = Log(time=t, position=x, force=2.0 * a + 0.5)  # 2 kg, 0.5 N of friction
    >>> est = estimate(log, mass=2.0)
    >>> bool(abs(np.median(est.friction_smoothed) - 0.5) < 0.05)
    True
    """
    if not isinstance(log, Log):
        raise ValueError(f"log must be a nanostage.io.Log, got {type(log).__name__}")
    mass = check.positive("mass", mass, "kg")
    k = resolve_force_constant(log, force_constant)
    tuning = None
    if observer_config is None:
        tuning = tune_observer(log, mass, k)
        observer_config = tuning.config
    elif not isinstance(observer_config, ObserverConfig):
        raise ValueError(
            f"observer_config must be an ObserverConfig, got {type(observer_config).__name__}"
        )
    obs = observer_for_log(log, mass, k, observer_config)
    result = rts_smoother(obs, log.drive, log.position)
    return FrictionEstimate(
        log=log, mass=mass, force_constant=k, config=observer_config, result=result, tuning=tuning
    )
