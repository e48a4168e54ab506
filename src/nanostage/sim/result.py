"""The result of a closed-loop run: named signals with units, metrics, export, plot."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import metrics
from ..io import atomic_write_text
from .verdicts import Verdicts, verdicts_of

#: signal name -> unit, in the order of ``to_frame`` / ``trace.csv``
SIGNALS: dict[str, str] = {
    "t": "s",
    "reference": "m",
    "position": "m",
    "measured_position": "m",
    "error": "m",
    "velocity": "m/s",
    "current": "A",
    "friction": "N",
    "friction_estimate": "N",
    "innovation": "m",
    "nis": "1",
}


def column_name(name: str, unit: str) -> str:
    """A file's column name for a signal: ``name_unit``, as every nanostage file writes it.

    ``("t", "s")`` -> ``t_s``, ``("velocity", "m/s")`` -> ``velocity_m_s``,
    ``("current", "A")`` -> ``current_a`` (the convention of ``estimate.csv`` too).

    Parameters
    ----------
    name : str
        The signal.
    unit : str
        Its SI unit.

    Returns
    -------
    str
        The column name.
    """
    return f"{name}_{unit.replace('/', '_').lower()}"


def verdict_summary(v: Verdicts) -> dict[str, Any]:
    """The verdict entries of a summary (JSON-ready: NaN as None).

    Parameters
    ----------
    v : Verdicts
        Metrics and verdicts of a window.

    Returns
    -------
    dict
        ``limit_cycle``, ``limit_cycle_hz``, ``tracking``, ``correlation``,
        ``range_ratio``.
    """

    def num(x: float) -> float | None:
        return None if x != x else x

    return {
        "limit_cycle": v.limit_cycle,
        "limit_cycle_hz": num(v.limit_cycle_hz),
        "tracking": v.tracking,
        "correlation": num(v.correlation),
        "range_ratio": num(v.range_ratio),
    }


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Signals of a closed-loop run, one sample per control period (SI units).

    ``error`` is ``reference - measured_position``: the tracking error as the
    interferometer sees it, the quantity of the founding paper's NRMSE (eq. 8).

    Parameters
    ----------
    t : numpy.ndarray
        Control instants (s).
    reference : numpy.ndarray
        Reference position (m).
    position : numpy.ndarray
        True slider position (m).
    measured_position : numpy.ndarray
        Interferometer reading used by the controller (m).
    error : numpy.ndarray
        ``reference - measured_position`` (m).
    velocity : numpy.ndarray
        True slider velocity (m/s).
    current : numpy.ndarray
        Current command after the DAC (A).
    friction : numpy.ndarray
        True friction force (N).
    friction_estimate : numpy.ndarray
        Observer's friction estimate (N); zeros without an observer.
    innovation : numpy.ndarray
        Observer innovation ``z - x_pred`` (m); zeros without an observer.
    nis : numpy.ndarray
        Normalised innovation squared ``nu^2 / (H P- H' + R_k)`` of a Kalman observer
        (dimensionless, mean 1 for a consistent filter); zeros for the compensators
        without an innovation covariance.
    stable : bool
        False if the run diverged or stayed saturated too long.
    reason : str
        Why the run is not stable ("" when it is).
    saturated_fraction : float
        Fraction of control periods at the current limit.
    metadata : dict
        What was run (stage, controller, observer, trajectory, seed).
    limit_cycle : bool
        The error oscillates on after the transient, over ``t >= metric_start``
        (:mod:`nanostage.sim.verdicts`): a stable loop may still cycle.
    tracking : bool or None
        The measured position follows the reference over ``t >= metric_start``
        (correlation and range ratio); None when the reference is constant there.
    metric_start : float
        Start of the window of ``limit_cycle`` and ``tracking`` (s).
    verdict_threshold : float
        Hysteresis of the limit-cycle detector (m), from the plant's sensor.
    planned_samples : int
        Control periods the run was to have (more than ``t.size`` if it stopped).
    """

    t: np.ndarray
    reference: np.ndarray
    position: np.ndarray
    measured_position: np.ndarray
    error: np.ndarray
    velocity: np.ndarray
    current: np.ndarray
    friction: np.ndarray
    friction_estimate: np.ndarray
    innovation: np.ndarray
    nis: np.ndarray
    stable: bool
    reason: str = ""
    saturated_fraction: float = 0.0
    metadata: dict[str, Any] = field(default_factory=dict)
    limit_cycle: bool = False
    tracking: bool | None = True
    metric_start: float = 0.0
    verdict_threshold: float = 1e-9
    planned_samples: int = 0

    def __repr__(self) -> str:
        # a summary, as python-control's TimeResponseData prints one: no arrays
        signals = [
            f.name
            for f in dataclasses.fields(self)
            if isinstance(getattr(self, f.name), np.ndarray)
        ]
        t_end = float(self.t[-1]) if self.t.size else 0.0
        verdict = "stable" if self.stable else f"unstable ({self.reason})"
        try:
            nrmse = f"{self.nrmse(self.metric_start):.3g} %"
        except (ValueError, ZeroDivisionError, IndexError):
            nrmse = "n/a"
        return (
            f"SimulationResult({self.t.size} samples, 0 to {t_end:.6g} s, {verdict}, "
            f"NRMSE {nrmse}, limit_cycle={self.limit_cycle}, tracking={self.tracking} "
            f"from t = {self.metric_start:g} s, observer={self.metadata.get('observer')!r}; "
            f"signals {', '.join(signals)})"
        )

    def verdicts(self, start: float | None = None) -> Verdicts:
        """Metrics and verdicts over ``t >= start`` (:mod:`nanostage.sim.verdicts`).

        Parameters
        ----------
        start : float, optional
            Start of the window (s); ``metric_start`` if omitted.

        Returns
        -------
        Verdicts
            NRMSE, rms, peak, limit cycle (with its frequency), tracking (with the
            correlation and range ratio).
        """
        start = self.metric_start if start is None else float(start)
        period = float(self.t[1] - self.t[0]) if self.t.size > 1 else 1.0
        planned = max(self.planned_samples, self.t.size)
        return verdicts_of(
            self.t,
            self.reference,
            self.measured_position,
            start,
            period,
            self.verdict_threshold,
            planned,
        )

    def _window(self, start: float) -> np.ndarray:
        return self.t >= start

    def nrmse(self, start: float = 0.0) -> float:
        """NRMSE (%) of the measured position, the founding paper's eq. (8).

        Parameters
        ----------
        start : float
            Evaluate from this time on (s), e.g. after the start-up transient.

        Returns
        -------
        float
            ``sqrt(mean(e^2) / var(x_ref)) * 100``.
        """
        w = self._window(start)
        return metrics.nrmse(self.reference[w], self.measured_position[w])

    def rms_error(self, start: float = 0.0) -> float:
        """RMS tracking error (m).

        Parameters
        ----------
        start : float
            Evaluate from this time on (s).

        Returns
        -------
        float
            ``sqrt(mean(e^2))``.
        """
        w = self._window(start)
        return metrics.rms(self.reference[w], self.measured_position[w])

    def peak_error(self, start: float = 0.0) -> float:
        """Peak absolute tracking error (m).

        Parameters
        ----------
        start : float
            Evaluate from this time on (s).

        Returns
        -------
        float
            ``max |e|``.
        """
        w = self._window(start)
        return metrics.peak(self.reference[w], self.measured_position[w])

    def tracking_errors(self, start: float = 0.0) -> metrics.TrackingErrors:
        """:meth:`nrmse`, :meth:`rms_error` and :meth:`peak_error` at once, each to the bit.

        Parameters
        ----------
        start : float
            Evaluate from this time on (s).

        Returns
        -------
        nanostage.metrics.TrackingErrors
            ``nrmse_percent``, ``rms`` and ``peak`` (m).

        Raises
        ------
        ValueError
            As :meth:`nrmse`: a constant reference over the window.
        """
        w = self._window(start)
        return metrics.tracking_errors(self.reference[w], self.measured_position[w])

    def signals(self) -> dict[str, np.ndarray]:
        """The named signals, in :data:`SIGNALS` order.

        Returns
        -------
        dict of str to numpy.ndarray
            Signal name to array (SI units, see :data:`SIGNALS`).
        """
        return {name: getattr(self, name) for name in SIGNALS}

    def to_frame(self):
        """The signals as a pandas DataFrame, columns ``name_unit`` (``t_s``, ``position_m``).

        Returns
        -------
        pandas.DataFrame
            One row per control period.
        """
        try:
            import pandas as pd
        except ImportError:  # pragma: no cover - depends on the environment
            raise ImportError("to_frame needs pandas: pip install 'nanostage[frame]'") from None
        return pd.DataFrame({column_name(n, u): getattr(self, n) for n, u in SIGNALS.items()})

    def summary(self, start: float = 0.0) -> dict[str, Any]:
        """Headline figures in the units users read: nm, %.

        Parameters
        ----------
        start : float
            Evaluate from this time on (s).

        Returns
        -------
        dict
            ``nrmse_percent``, ``rms_error_nm``, ``peak_error_nm``, ``stable``, ``reason``,
            the verdicts over the same window (``limit_cycle``, ``limit_cycle_hz``,
            ``tracking``, ``correlation``, ``range_ratio``), ``saturated_fraction``,
            ``evaluated_from_s`` and the metadata.
        """
        ok = self.t.size > 1 and np.var(self.reference[self._window(start)]) > 0
        v = self.verdicts(start)
        return {
            "nrmse_percent": self.nrmse(start) if ok else None,
            "rms_error_nm": self.rms_error(start) * 1e9,
            "peak_error_nm": self.peak_error(start) * 1e9,
            "stable": self.stable,
            "reason": self.reason,
            **verdict_summary(v),
            "saturated_fraction": self.saturated_fraction,
            "evaluated_from_s": start,
            **self.metadata,
        }

    def write_csv(self, path: str | Path) -> Path:
        """Write the signals to ``path`` as CSV (header ``t_s,reference_m,...``), atomically.

        Parameters
        ----------
        path : str or pathlib.Path
            Destination file.

        Returns
        -------
        pathlib.Path
            The path written.
        """
        import io

        header = ",".join(column_name(n, u) for n, u in SIGNALS.items())
        data = np.column_stack([getattr(self, n) for n in SIGNALS])
        buf = io.StringIO()
        np.savetxt(buf, data, delimiter=",", header=header, comments="", fmt="%.10g")
        return atomic_write_text(path, buf.getvalue())

    def save(self, directory: str | Path, start: float = 0.0) -> Path:
        """Write ``trace.csv`` and ``summary.json`` into ``directory`` (created if missing).

        Parameters
        ----------
        directory : str or pathlib.Path
            Output folder.
        start : float
            Start of the metric window (s).

        Returns
        -------
        pathlib.Path
            The folder.
        """
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        self.write_csv(out / "trace.csv")
        atomic_write_text(out / "summary.json", json.dumps(self.summary(start), indent=2) + "\n")
        return out

    def plot(self, axes=None):
        """Reference vs position and the tracking error (the paper's Fig. 4/5 layout).

        Parameters
        ----------
        axes : sequence of matplotlib.axes.Axes, optional
            Two axes to draw into; a new figure if omitted.

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        from .plot import plot_tracking

        return plot_tracking(self, axes)
