"""The conditions of the constant-R study: one candidate mechanism each, and the friction
curve whose slope decides (:func:`friction_slope`, :func:`stribeck_at_cruise`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ... import _validate as check
from ...friction import GMS, FrictionModel
from ...stage import Stage


def friction_slope(model: FrictionModel, velocity: float) -> float:
    """Slope ``dF/dv`` of the steady-state friction curve at ``velocity`` (N s/m).

    Central difference of ``model.steady_state`` over ``+-1e-3 |velocity|``. Negative
    values (the Stribeck regime) act on the sliding slider as negative damping.

    Parameters
    ----------
    model : FrictionModel
        Any friction model.
    velocity : float
        Sliding velocity (m/s), non-zero.

    Returns
    -------
    float
        ``dF/dv`` (N s/m).
    """
    v = check.finite("velocity", velocity, "m/s")
    if v == 0.0:
        raise ValueError("velocity must be non-zero (the curve has its jump at v = 0)")
    h = 1e-3 * abs(v)
    return float((model.steady_state(v + h) - model.steady_state(v - h)) / (2 * h))


def stribeck_at_cruise() -> GMS:
    """The default stage's GMS friction with a Stribeck drop around the cruise speed.

    ``Fc = 0.5 N``, ``Fs = 1.1 N``, ``vs = 0.5 mm/s`` (the default: 0.2 N, 0.25 N,
    0.1 mm/s); pre-rolling (2 µm, 16 elements), ``C`` and ``sigma2`` as the default. At
    0.4 mm/s its slope is ``dF/dv = -1.01 kN s/m`` (:func:`friction_slope`).

    Returns
    -------
    GMS
        The friction model.
    """
    return GMS.from_presliding(
        coulomb_force=0.5,
        static_force=1.1,
        presliding_distance=2e-6,
        n_elements=16,
        stribeck_velocity=5e-4,
        viscous_coefficient=2.0,
        attraction=2e3,
    )


@dataclass(frozen=True)
class Condition:
    """One variation of the study: stage fields, PID crossover and observer gain.

    Parameters
    ----------
    label : str
        Short unique name.
    justification : str
        One line: what is varied and why it is physically plausible (or not).
    changes : mapping or tuple of (str, value) pairs
        :class:`~nanostage.stage.Stage` fields to replace (e.g. ``sensor_noise``,
        ``friction``); a value may be a function of the base stage (e.g. a delay in
        sensor samples). Stored as a tuple of pairs.
    bandwidth_hz : float, optional
        PID crossover (Hz); the study's if omitted.
    r_scale : float
        Factor on the observer's base ``R`` (both schedules), > 0; below 1 raises the
        observer bandwidth as ``r_scale**(-1/6)``.
    keep : bool
        Keep this condition's signals for the figure.
    """

    label: str
    justification: str
    changes: tuple[tuple[str, Any], ...] = ()
    bandwidth_hz: float | None = None
    r_scale: float = 1.0
    keep: bool = False

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if not isinstance(self.label, str) or not self.label:
            raise ValueError(f"label must be a non-empty string, got {self.label!r}")
        if not isinstance(self.justification, str):
            raise ValueError(f"justification must be a string, got {self.justification!r}")
        pairs = tuple(self.changes.items() if isinstance(self.changes, Mapping) else self.changes)
        names = {f.name for f in dataclasses.fields(Stage)}
        unknown = sorted(str(k) for k, _ in pairs if k not in names)
        if unknown:
            raise ValueError(f"changes: unknown Stage field(s) {', '.join(unknown)}")
        set_(self, "changes", pairs)
        if self.bandwidth_hz is not None:
            set_(self, "bandwidth_hz", check.positive("bandwidth_hz", self.bandwidth_hz, "Hz"))
        set_(self, "r_scale", check.in_range("r_scale", self.r_scale, 0.0, 1e12, low_open=True))

    def apply(self, stage: Stage) -> Stage:
        """The stage with this condition's changes.

        Parameters
        ----------
        stage : Stage
            The base stage.

        Returns
        -------
        Stage
            ``stage.replace(**changes)``.
        """
        return stage.replace(**{k: (v(stage) if callable(v) else v) for k, v in self.changes})


def one_ms_of_delay(stage: Stage) -> int:
    """Sensor samples in 1 ms of measurement delay on ``stage`` (at least one).

    Parameters
    ----------
    stage : Stage
        The base stage.

    Returns
    -------
    int
        ``round(1e-3 * sensor_rate)``.
    """
    return max(1, round(1e-3 * stage.sensor_rate))


def default_conditions() -> tuple[Condition, ...]:
    """The study's conditions: the default stage, then one candidate mechanism each.

    Returns
    -------
    tuple of Condition
        Eight conditions; the last (Stribeck friction with a 30 Hz PID) is kept for the
        figure. Numbers in the justifications are from ``docs/calibration.md``.
    """
    noise = {"sensor_noise": 30e-9}
    stribeck = {"friction": stribeck_at_cruise()}
    return (
        Condition("default", "Stage.default() with the study's PID (docs/stage.md)"),
        Condition(
            "noisy sensor",
            "30 nm interferometer noise (100x default): what 75 µs of timing jitter gives "
            "at 0.4 mm/s; noise enters the loop linearly",
            noise,
        ),
        Condition(
            "fast observer + noise",
            "R / 1e4: observer bandwidth 136 Hz instead of 29 Hz, with the 30 nm noise",
            noise,
            r_scale=1e-4,
        ),
        Condition(
            "PID 30 Hz",
            "crossover near the observer's 29 Hz; it reproduces the paper's PID NRMSE "
            "with the default friction (docs/stage.md)",
            bandwidth_hz=30.0,
        ),
        Condition(
            "ripple 28 Hz, PID 30 Hz",
            "20 mN force ripple of 14 µm period, 28 Hz at 0.4 mm/s: the frequency the "
            "constant-R observer amplifies most (worst case, not a voice-coil feature)",
            {"ripple_amplitude": 0.02, "ripple_period": 14e-6},
            bandwidth_hz=30.0,
        ),
        Condition(
            "delay 1 ms + fast observer",
            "1 ms of delay the observer does not model (25 samples at 25 kHz), with "
            "R / 1e4 (PID tuned for the delay)",
            {"measurement_delay": one_ms_of_delay},
            r_scale=1e-4,
        ),
        Condition(
            "Stribeck at cruise, PID 80 Hz",
            "friction falling at 0.4 mm/s (Fc 0.5 N, Fs 1.1 N, vs 0.5 mm/s: "
            "dF/dv = -1.0 kN s/m) with the default 80 Hz PID",
            stribeck,
        ),
        Condition(
            "Stribeck at cruise, PID 30 Hz",
            "the same friction with a 30 Hz PID: -1.0 kN s/m exceeds what the constant-R "
            "loop tolerates (0.89) but not the adaptive-R loop (1.22) or the PID (1.35)",
            stribeck,
            bandwidth_hz=30.0,
            keep=True,
        ),
    )
