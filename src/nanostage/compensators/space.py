"""What ``nanostage tune`` may change in each compensator kind: its search space.

A :class:`SearchSpace` lists the kind's tunable design parameters (:class:`Parameter`:
name, unit, bounds, log or linear, integer), their values in the kind's default design
on a nominal stage (the start of a search) and builds the compensator from a set of
values. One builder per kind is registered in :data:`SPACES`; a kind without one (the
model feedforward: its design is the stage's friction model, nothing to tune) is
refused by :func:`search_space`, naming the kinds that have one.

==================================================  ======================================
kind                                                tunable parameters
==================================================  ======================================
``kalman``                                          ``Q_x, Q_v, Q_F, Q_dF`` (R held: only
                                                    ``Q / R`` sets the gain)
``kalman-adaptive``, ``kalman-reference``           the same + ``reference_velocity``,
                                                    ``exponent`` of the R law
``kalman-mehra``                                    the same Q + ``window`` (innovations)
``kalman-sage-husa``                                the same Q + ``forgetting``
``dob``                                             ``bandwidth_hz``, ``order`` (Q-filter)
``eso``                                             ``bandwidth_hz``
``feedforward+kalman``                              the residual observer's ``Q_x, Q_v,
                                                    Q_F, Q_dF`` (the model is the stage's)
==================================================  ======================================

Search coordinates (:meth:`SearchSpace.decode`): a log parameter moves in decades from its
start, a linear one in its unit; the start is ``u = 0``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ._base import Compensator, registered
from .dob import DisturbanceObserver
from .eso import ExtendedStateObserver
from .feedforward import FeedforwardKalman
from .kalman import KalmanFrictionObserver
from .schedules import CovarianceMatchingR, SageHusaR, VelocityScaledR

if TYPE_CHECKING:  # pragma: no cover
    from ..stage import Stage

#: decades either side of the starting Q the search may go
Q_DECADES = 6.0
#: the R law's reference velocity (m/s) and exponent
VREF_BOUNDS = (1e-7, 1e-2)
EXPONENT_BOUNDS = (0.5, 4.0)
#: covariance-matching window (innovations) and Sage-Husa forgetting factor
WINDOW_BOUNDS = (50.0, 50_000.0)
FORGETTING_BOUNDS = (0.99, 0.99999)
#: a linear observer's disturbance bandwidth (Hz): from 1 Hz to this fraction of the
#: control rate (a tenth of it: 625 Hz at 6.25 kHz, where the ZOH phase is 18 degrees)
BANDWIDTH_LOW_HZ = 1.0
BANDWIDTH_HIGH_RATE = 0.1


@dataclass(frozen=True)
class Parameter:
    """One tunable design parameter.

    Parameters
    ----------
    name : str
        Its key in the config file and the tuning record.
    unit : str
        SI unit ("" if none).
    low, high : float
        Bounds, ``low < high`` (both > 0 for a log parameter).
    log : bool
        Searched in decades (True) or in its unit.
    integer : bool
        Rounded to an integer.
    step : float
        Size of the first simplex step (decades, or the unit).
    """

    name: str
    unit: str
    low: float
    high: float
    log: bool = True
    integer: bool = False
    step: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high):
            raise ValueError(
                f"{self.name}: bounds must be finite with low < high, got {self.low}, {self.high}"
            )
        if self.log and self.low <= 0:
            raise ValueError(f"{self.name}: a log parameter needs low > 0, got {self.low}")
        if not self.step > 0:
            raise ValueError(f"{self.name}: step must be > 0, got {self.step}")


@dataclass(frozen=True)
class SearchSpace:
    """The tunable parameters of one kind on one nominal stage, and its builder.

    Parameters
    ----------
    kind : str
        The compensator kind.
    parameters : tuple of Parameter
        What is searched.
    start : tuple of float
        The values of the kind's default design (inside the bounds).
    build : callable
        ``values (dict) -> Compensator``, designed on the nominal stage.
    """

    kind: str
    parameters: tuple[Parameter, ...]
    start: tuple[float, ...]
    build: Callable[[Mapping[str, float]], Compensator]

    def __post_init__(self) -> None:
        if len(self.start) != len(self.parameters):
            raise ValueError(
                f"{self.kind}: {len(self.parameters)} parameters, {len(self.start)} start values"
            )
        for p, v in zip(self.parameters, self.start, strict=True):
            if not p.low <= v <= p.high:
                raise ValueError(f"{self.kind}: start {p.name} = {v!r} outside [{p.low}, {p.high}]")

    @property
    def names(self) -> tuple[str, ...]:
        """The parameters' names."""
        return tuple(p.name for p in self.parameters)

    @property
    def steps(self) -> np.ndarray:
        """First simplex step of each coordinate."""
        return np.array([p.step for p in self.parameters])

    def decode(self, u: Sequence[float]) -> dict[str, float]:
        """The parameter values at search coordinates ``u`` (the start at ``u = 0``).

        A log parameter is ``start * 10**u`` with ``u`` clipped to the bounds' decades, a
        linear one ``clip(start + u)``; integers are rounded (inside the bounds).

        Parameters
        ----------
        u : sequence of float
            One coordinate per parameter.

        Returns
        -------
        dict
            ``{name: value}``.
        """
        values = {}
        for p, v0, ui in zip(self.parameters, self.start, u, strict=True):
            if p.log:
                lo, hi = math.log10(p.low / v0), math.log10(p.high / v0)
                v = v0 * 10.0 ** float(np.clip(ui, lo, hi))
            else:
                v = float(np.clip(v0 + ui, p.low, p.high))
            if p.integer:
                v = float(min(max(round(v), math.ceil(p.low)), math.floor(p.high)))
            values[p.name] = float(v)
        return values

    def at_bounds(self, values: Mapping[str, float]) -> list[str]:
        """Names of the parameters on a bound (the optimum may lie beyond).

        Parameters
        ----------
        values : mapping
            ``{name: value}``.

        Returns
        -------
        list of str
            The parameters within 1e-9 (relative) of ``low`` or ``high``.
        """
        return [
            p.name
            for p in self.parameters
            if any(abs(values[p.name] - b) <= 1e-9 * abs(b) for b in (p.low, p.high))
        ]


def _q_parameters(start: KalmanFrictionObserver) -> tuple[list[Parameter], list[float]]:
    names = ("Q_x", "Q_v", "Q_F", "Q_dF")
    units = ("m^2", "m^2/s^2", "N^2", "N^2/s^2")
    q = np.diag(start.Q)
    params = [
        Parameter(n, u, float(q0) * 10.0**-Q_DECADES, float(q0) * 10.0**Q_DECADES)
        for n, u, q0 in zip(names, units, q, strict=True)
    ]
    return params, [float(v) for v in q]


def _kalman_space(kind: str, stage: Stage) -> SearchSpace:
    cls = registered()[kind]
    start = cls.for_stage(stage)
    params, values = _q_parameters(start)
    law = start.r_schedule
    extra: list[tuple[Parameter, float]] = []
    if isinstance(law, VelocityScaledR):  # the velocity- and the reference-scaled law
        extra = [
            (
                Parameter("reference_velocity", "m/s", *VREF_BOUNDS, step=0.5),
                law.reference_velocity,
            ),
            (Parameter("exponent", "", *EXPONENT_BOUNDS, log=False, step=0.5), law.exponent),
        ]
    elif isinstance(law, CovarianceMatchingR):
        extra = [(Parameter("window", "", *WINDOW_BOUNDS, integer=True, step=0.5), law.window)]
    elif isinstance(law, SageHusaR):
        extra = [
            (
                Parameter("forgetting", "", *FORGETTING_BOUNDS, log=False, step=4e-4),
                law.forgetting,
            )
        ]
    law_names = [p.name for p, _ in extra]

    def build(v: Mapping[str, float]) -> Compensator:
        changes = {n: (int(v[n]) if n == "window" else float(v[n])) for n in law_names}
        return cls(
            start.mass,
            start.force_constant,
            start.period,
            Q=np.array([v[p.name] for p in params]),
            R=start.R,
            r_schedule=dataclasses.replace(law, **changes) if changes else law,
        )

    return SearchSpace(
        kind,
        tuple(params) + tuple(p for p, _ in extra),
        tuple(values) + tuple(float(x) for _, x in extra),
        build,
    )


def _bandwidth_parameter(stage: Stage) -> Parameter:
    return Parameter(
        "bandwidth_hz",
        "Hz",
        BANDWIDTH_LOW_HZ,
        BANDWIDTH_HIGH_RATE * stage.control_rate,
        step=0.3,
    )


def _dob_space(kind: str, stage: Stage) -> SearchSpace:
    start = DisturbanceObserver.for_stage(stage)

    def build(v: Mapping[str, float]) -> Compensator:
        return DisturbanceObserver.matched(stage, v["bandwidth_hz"], order=int(v["order"]))

    return SearchSpace(
        kind,
        (_bandwidth_parameter(stage), Parameter("order", "", 3, 8, log=False, integer=True)),
        (start.disturbance_bandwidth_hz(), float(start.order)),
        build,
    )


def _eso_space(kind: str, stage: Stage) -> SearchSpace:
    start = ExtendedStateObserver.for_stage(stage)

    def build(v: Mapping[str, float]) -> Compensator:
        return ExtendedStateObserver.matched(stage, v["bandwidth_hz"])

    return SearchSpace(
        kind, (_bandwidth_parameter(stage),), (start.disturbance_bandwidth_hz(),), build
    )


def _feedforward_kalman_space(kind: str, stage: Stage) -> SearchSpace:
    start = FeedforwardKalman.for_stage(stage)
    params, values = _q_parameters(start.kalman)

    def build(v: Mapping[str, float]) -> Compensator:
        k = start.kalman
        kalman = KalmanFrictionObserver(
            k.mass,
            k.force_constant,
            k.period,
            Q=np.array([v[p.name] for p in params]),
            R=k.R,
            r_schedule=k.r_schedule,
        )
        return dataclasses.replace(start, kalman=kalman)

    return SearchSpace(kind, tuple(params), tuple(values), build)


#: kind -> builder of its search space on a nominal stage
SPACES: dict[str, Callable[[str, Stage], SearchSpace]] = {
    "kalman": _kalman_space,
    "kalman-adaptive": _kalman_space,
    "kalman-reference": _kalman_space,
    "kalman-mehra": _kalman_space,
    "kalman-sage-husa": _kalman_space,
    "dob": _dob_space,
    "eso": _eso_space,
    "feedforward+kalman": _feedforward_kalman_space,
}


def tunable_kinds() -> tuple[str, ...]:
    """The registered kinds with a search space, in registration order.

    Returns
    -------
    tuple of str
        The choices of ``nanostage tune --compensator``.
    """
    return tuple(k for k in registered() if k in SPACES)


def search_space(kind: str, stage: Stage) -> SearchSpace:
    """The search space of ``kind`` on the nominal ``stage``.

    Parameters
    ----------
    kind : str
        One of :func:`tunable_kinds`.
    stage : Stage
        The nominal stage the compensator is designed on.

    Returns
    -------
    SearchSpace
        Its parameters, start and builder.

    Raises
    ------
    ValueError
        For a kind without one, naming the kinds that have one.
    """
    if kind not in tunable_kinds():
        raise ValueError(
            f"compensator {kind!r} has no tunable parameters; tunable kinds: "
            f"{', '.join(tunable_kinds())}"
        )
    return SPACES[kind](kind, stage)
