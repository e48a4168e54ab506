"""The result of one loop's analysis: its responses on the grid and its figures of merit."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _validate as check

#: metrics of :meth:`LoopAnalysis.metrics`, in the order of ``analysis.json``
METRICS = (
    "crossover_hz",
    "gain_margin_db",
    "phase_margin_deg",
    "disk_margin",
    "peak_sensitivity",
    "peak_complementary",
)


def _response(system, frequency_hz: np.ndarray, period: float) -> np.ndarray:
    """``system(e^{j w T})`` at ``frequency_hz`` (complex), by python-control."""
    return np.asarray(system(np.exp(2j * np.pi * np.asarray(frequency_hz) * period)))


@dataclass(frozen=True, eq=False)
class LoopAnalysis:
    """Frequency responses and figures of merit of one loop.

    Parameters
    ----------
    label : str
        ``"pid"``, ``"pid+kf"``, ``"pid+kf-adaptive @ 0.4 mm/s"``, ...
    speed : float
        Speed (m/s) at which a velocity schedule is frozen (0 for a constant one).
    frequency_hz : numpy.ndarray
        The grid (Hz).
    loop_gain, sensitivity, complementary, process_sensitivity, reference_to_error :
        numpy.ndarray
        ``L``, ``S``, ``T``, ``PS`` (m/N), ``E/R`` on the grid (complex).
    crossover_hz : float
        Lowest gain crossover ``|L| = 1`` (Hz).
    gain_margin_db : float
        Upper gain margin (dB): the smallest gain factor above 1 at a phase crossover
        that destabilises the loop (``inf`` if none). Margins are 0 for a loop that is
        unstable already (``stable`` False).
    lower_gain_margin_db : float
        Lower gain margin (dB, <= 0): the largest gain factor below 1 that does
        (``-inf`` if none; a PID on a mass plant has one at low frequency).
    phase_margin_deg : float
        Smallest phase margin over the gain crossovers (degrees): the angle between
        ``L`` and -1 there, in [0, 180].
    disk_margin : float
        Balanced (skew 0) disk margin ``alpha`` of ``control.disk_margins``.
    disk_gain_margin_db, disk_phase_margin_deg : float
        The gain (dB) and phase (degrees) variations the disk guarantees together.
    peak_sensitivity, peak_complementary : float
        ``max |S|`` and ``max |T|`` up to Nyquist.
    peak_sensitivity_hz : float
        Where ``|S|`` peaks (Hz).
    stable : bool
        Whether every closed-loop pole lies inside the unit circle.
    pole_radius : float
        Largest closed-loop pole magnitude.
    observer_bandwidth_hz : float
        The compensator's bandwidth at ``speed`` (NaN for the PID alone).
    systems : LoopSystems
        The python-control systems (for responses at other frequencies).
    """

    label: str
    speed: float
    frequency_hz: np.ndarray = field(repr=False)
    loop_gain: np.ndarray = field(repr=False)
    sensitivity: np.ndarray = field(repr=False)
    complementary: np.ndarray = field(repr=False)
    process_sensitivity: np.ndarray = field(repr=False)
    reference_to_error: np.ndarray = field(repr=False)
    crossover_hz: float
    gain_margin_db: float
    lower_gain_margin_db: float
    phase_margin_deg: float
    disk_margin: float
    disk_gain_margin_db: float
    disk_phase_margin_deg: float
    peak_sensitivity: float
    peak_sensitivity_hz: float
    peak_complementary: float
    stable: bool
    pole_radius: float
    observer_bandwidth_hz: float
    systems: Any = field(repr=False)

    def response(self, name: str, frequency_hz: np.ndarray | float) -> np.ndarray:
        """One closed-loop map at any frequencies (Hz), evaluated from its system.

        Parameters
        ----------
        name : str
            ``loop_gain``, ``sensitivity``, ``complementary``, ``process_sensitivity`` or
            ``reference_to_error``.
        frequency_hz : float or array_like
            Frequencies (Hz).

        Returns
        -------
        numpy.ndarray
            Complex responses.
        """
        names = (
            "loop_gain",
            "sensitivity",
            "complementary",
            "process_sensitivity",
            "reference_to_error",
        )
        if name not in names:
            raise ValueError(f"name must be one of {', '.join(names)}, got {name!r}")
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=np.float64))
        return _response(getattr(self.systems, name), f, self.systems.loop_gain.dt)

    def force_sensitivity(self, frequency_hz: np.ndarray | float, hold: float = 0.0) -> np.ndarray:
        """Position response (m/N) at the control instants to a sinusoidal force on the
        driven body that is continuous (``hold = 0``) or held over steps of ``hold``
        seconds: ``P_h(e^{j w h}) e^{-j w D} S(e^{j w T})``.

        ``P_h`` is the force channel sampled with a hold of ``hold`` (``control.c2d``;
        the continuous ``P(j w)`` for 0), ``D`` the measurement delay. The loop acts on
        the samples, so the response of the samples is the open-loop one times ``S``
        (exact at the fundamental; Franklin, Powell & Workman 1998, ch. 4). With
        ``hold = T`` this is :attr:`process_sensitivity` (a force injected at the DAC).

        Parameters
        ----------
        frequency_hz : float or array_like
            Frequencies (Hz), below the Nyquist rate of the control period.
        hold : float
            Hold time of the force (s), >= 0: 0, or a divisor of the control period that
            also divides the measurement delay (the response of a held force between its
            hold instants is no shifted copy of the response at them).

        Returns
        -------
        numpy.ndarray
            Complex responses (m/N).
        """
        import control as ct

        f = np.atleast_1d(np.asarray(frequency_hz, dtype=np.float64))
        h = check.nonnegative("hold", hold, "s")
        plant = self.systems.force_plant
        T = self.systems.loop_gain.dt
        D = self.systems.measurement_delay
        if h > 0.0:
            for name, span in (("control period", T), ("measurement delay", D)):
                q = span / h
                if abs(q - round(q)) > 1e-9 * max(q, 1.0):
                    raise ValueError(
                        f"hold must divide the {name} ({span:g} s) or be 0, got {hold!r}"
                    )
        w = 2 * np.pi * f
        if h == 0.0:
            p = np.asarray(plant(1j * w))
        else:
            p = np.asarray(ct.c2d(plant, h, method="zoh")(np.exp(1j * w * h)))
        delay = np.exp(-1j * w * D)
        return np.reshape(p, f.shape) * delay * self.response("sensitivity", f)

    def metrics(self) -> dict[str, Any]:
        """The scalar figures of merit (JSON-ready; ``inf`` and NaN as None).

        Returns
        -------
        dict
            :data:`METRICS` first, then the others.
        """
        keys = (
            *METRICS,
            "lower_gain_margin_db",
            "disk_gain_margin_db",
            "disk_phase_margin_deg",
            "peak_sensitivity_hz",
            "stable",
            "pole_radius",
            "observer_bandwidth_hz",
            "speed",
        )
        out: dict[str, Any] = {}
        for key in keys:
            value = getattr(self, key)
            if isinstance(value, bool):
                out[key] = value
            else:
                out[key] = float(value) if math.isfinite(value) else None
        out["speed_m_s"] = out.pop("speed")
        return out

    def to_dict(self) -> dict[str, Any]:
        """:meth:`metrics` and the responses on the grid as magnitude (dB) and phase (deg).

        Returns
        -------
        dict
            JSON-ready.
        """
        out: dict[str, Any] = {"label": self.label, **self.metrics()}
        out["frequency_hz"] = self.frequency_hz.tolist()
        for name in ("loop_gain", "sensitivity", "complementary", "process_sensitivity"):
            h = getattr(self, name)
            out[name] = {
                "magnitude_db": (20 * np.log10(np.abs(h))).tolist(),
                "phase_deg": np.degrees(np.unwrap(np.angle(h))).tolist(),
            }
        return out
