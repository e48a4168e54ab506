"""Observer tuning as a file: Q, R and the R schedule, independent of the stage.

``observer.toml`` (written by ``nanostage tune``, read by ``--observer-config``)::

    [observer]
    Q = [1e-16, 100.0, 1e17, 100.0]   # per-step variances of x, v, F, dF/dt (SI)
    R = 1e9                           # measurement variance (m^2)

    [observer.r_schedule]             # optional; constant R when absent
    kind = "velocity-scaled"
    reference_velocity = 2e-5         # m/s
    exponent = 2.0
    max_factor = 1e4

``kind`` is one of ``constant`` (no other keys), ``velocity-scaled`` and
``reference-scaled`` (``reference_velocity``, ``exponent``, ``max_factor``: on the
estimated or the reference speed), ``covariance-matching`` (``window``, ``floor_factor``,
``max_factor``) and ``sage-husa`` (``forgetting``, ``floor_factor``, ``max_factor``); see
:mod:`nanostage.compensators.schedules`.

The mass, force constant and period come from the stage (or the log) the observer runs on.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from .. import _validate as check
from ..io import atomic_write_text
from ..io.tomlfile import read_toml
from .kalman import NM2_TO_M2, PAPER_Q_NM, PAPER_R_NM, KalmanFrictionObserver
from .schedules import (
    SCHEDULES,
    ConstantR,
    CovarianceMatchingR,
    ReferenceScaledR,
    RSchedule,
    SageHusaR,
    VelocityScaledR,
)

#: TOML kind -> (law, its keys besides kind)
_LAWS: dict[str, tuple[type, tuple[str, ...]]] = {
    "velocity-scaled": (VelocityScaledR, ("reference_velocity", "exponent", "max_factor")),
    "reference-scaled": (ReferenceScaledR, ("reference_velocity", "exponent", "max_factor")),
    "covariance-matching": (CovarianceMatchingR, ("window", "floor_factor", "max_factor")),
    "sage-husa": (SageHusaR, ("forgetting", "floor_factor", "max_factor")),
}
_SCHEDULE_KEYS = {"kind"} | {k for _, keys in _LAWS.values() for k in keys}


@dataclass(frozen=True)
class ObserverConfig:
    """Diagonal ``Q``, ``R`` and the R schedule of a :class:`KalmanFrictionObserver`.

    Parameters
    ----------
    Q : tuple of float
        Per-step process variances of ``[x, v, F, dF/dt]`` (m^2, m^2/s^2, N^2, N^2/s^2),
        each >= 0.
    R : float
        Measurement variance (m^2), > 0.
    r_schedule : RSchedule
        How R varies (any law of :data:`~nanostage.compensators.schedules.SCHEDULES`).

    Examples
    --------
    >>> from nanostage.compensators import ObserverConfig
    >>> ObserverConfig.paper().R
    1000000000.0
    """

    Q: tuple[float, float, float, float]
    R: float
    r_schedule: RSchedule = field(default_factory=ConstantR)

    def __post_init__(self) -> None:
        # a string is iterable too ("1234" would read as 1, 2, 3, 4): only a sequence
        if isinstance(self.Q, str | bytes | dict) or not hasattr(self.Q, "__len__"):
            raise ValueError(f"Q must be a list of 4 non-negative variances, got {self.Q!r}")
        if len(self.Q) != 4:
            raise ValueError(f"Q must be 4 non-negative variances, got {len(self.Q)} values")
        names = ("Q[x]", "Q[v]", "Q[F]", "Q[dF/dt]")
        q = tuple(check.nonnegative(n, v) for n, v in zip(names, self.Q, strict=True))
        object.__setattr__(self, "Q", q)
        object.__setattr__(self, "R", check.positive("R", self.R, "m^2"))
        if not isinstance(self.r_schedule, SCHEDULES):
            names = ", ".join(c.__name__ for c in SCHEDULES)
            raise ValueError(
                f"r_schedule must be one of {names}, got {type(self.r_schedule).__name__}"
            )

    @classmethod
    def paper(cls, adaptive: bool = False) -> ObserverConfig:
        """The founding paper's tuning in SI (see :meth:`KalmanFrictionObserver.paper`).

        Parameters
        ----------
        adaptive : bool
            Velocity-scaled R (:meth:`VelocityScaledR.paper`) instead of a constant R.

        Returns
        -------
        ObserverConfig
            ``Q = diag(1e-16, 1e2, 1e17, 1e2)``, ``R = 1e9``.
        """
        # nm^2 -> m^2 (and likewise for nm/s, nN, nN/s), rounded to the printed digits
        return cls(
            Q=tuple(float(f"{q * NM2_TO_M2:.12g}") for q in PAPER_Q_NM),
            R=float(f"{PAPER_R_NM * NM2_TO_M2:.12g}"),
            r_schedule=VelocityScaledR.paper() if adaptive else ConstantR(),
        )

    def build(self, mass: float, force_constant: float, period: float) -> KalmanFrictionObserver:
        """The observer for a plant.

        Parameters
        ----------
        mass : float
            Slider mass (kg).
        force_constant : float
            Force constant (N/A); 1 when the input is a force.
        period : float
            Sampling period of the observer (s).

        Returns
        -------
        KalmanFrictionObserver
            The observer with this tuning.
        """
        return KalmanFrictionObserver(
            mass=mass,
            force_constant=force_constant,
            period=period,
            Q=np.array(self.Q),
            R=self.R,
            r_schedule=self.r_schedule,
        )

    # -- TOML -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The ``[observer]`` table as plain values.

        Returns
        -------
        dict
            ``{"observer": {"Q": [...], "R": ..., "r_schedule": {...}}}``.
        """
        table: dict[str, Any] = {"Q": list(self.Q), "R": self.R}
        for kind, (law, keys) in _LAWS.items():
            if type(self.r_schedule) is law:
                table["r_schedule"] = {"kind": kind} | {
                    k: getattr(self.r_schedule, k) for k in keys
                }
        return {"observer": table}

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "observer config") -> ObserverConfig:
        """Build from :meth:`to_dict`'s form, refusing unknown keys.

        Parameters
        ----------
        data : dict
            A mapping with an ``observer`` table.
        source : str
            Where the data came from, for error messages.

        Returns
        -------
        ObserverConfig
            The validated configuration.
        """
        unknown = sorted(set(data) - {"observer"})
        if unknown or not isinstance(data.get("observer"), dict):
            raise ValueError(f"{source}: expected one [observer] table, got keys {sorted(data)}")
        table = dict(data["observer"])
        extra = sorted(set(table) - {"Q", "R", "r_schedule"})
        if extra:
            raise ValueError(
                f"{source}: unknown key(s) {', '.join(extra)} in [observer] "
                "(allowed: Q, R, r_schedule)"
            )
        for key in ("Q", "R"):
            if key not in table:
                raise ValueError(f"{source}: [observer] is missing {key}")
        schedule: RSchedule = ConstantR()
        try:
            if "r_schedule" in table:
                sched = table["r_schedule"]
                if not isinstance(sched, dict):
                    raise ValueError("[observer.r_schedule] must be a table")
                bad = sorted(set(sched) - _SCHEDULE_KEYS)
                if bad:
                    raise ValueError(
                        f"unknown key(s) {', '.join(bad)} in [observer.r_schedule] "
                        f"(allowed: {', '.join(sorted(_SCHEDULE_KEYS))})"
                    )
                kind = sched.get("kind", "constant")
                if kind in _LAWS:
                    law, keys = _LAWS[kind]
                    args = {k: v for k, v in sched.items() if k != "kind"}
                    wrong = sorted(set(args) - set(keys))
                    if wrong:
                        raise ValueError(
                            f"key(s) {', '.join(wrong)} do not belong to kind {kind!r} in "
                            f"[observer.r_schedule] (allowed: {', '.join(keys)})"
                        )
                    schedule = law(**args)
                elif kind != "constant" or len(sched) > 1:
                    raise ValueError(
                        "[observer.r_schedule] kind must be 'constant' (no other keys) or "
                        f"one of {', '.join(repr(k) for k in _LAWS)}, got {kind!r}"
                    )
            return cls(Q=table["Q"], R=table["R"], r_schedule=schedule)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{source}: {exc}") from None

    @classmethod
    def from_toml(cls, path: str | Path) -> ObserverConfig:
        """Load ``observer.toml``.

        Parameters
        ----------
        path : str or pathlib.Path
            The file.

        Returns
        -------
        ObserverConfig
            The validated configuration.
        """
        return cls.from_dict(read_toml(path), source=str(path))

    def to_toml(self, path: str | Path | None = None) -> str:
        """The configuration as TOML; written atomically to ``path`` if given.

        Parameters
        ----------
        path : str or pathlib.Path, optional
            Destination file.

        Returns
        -------
        str
            The TOML text.
        """
        return _toml("observer tuning", self.to_dict(), path)


@dataclass(frozen=True)
class CompensatorConfig:
    """The tuned design parameters of a compensator that is not a Kalman observer.

    ``compensator.toml`` (written by ``nanostage tune --compensator KIND`` for ``dob``,
    ``eso`` and ``feedforward+kalman``, read by
    ``--observer-config`` with the same ``--compensator``)::

        [compensator]
        kind = "dob"
        bandwidth_hz = 41.5   # disturbance bandwidth (Hz), see compensators.bandwidth
        order = 3             # binomial Q-filter order

    The keys besides ``kind`` are the kind's search-space parameters
    (:func:`nanostage.compensators.space.search_space`); the Kalman kinds keep their
    tuning in ``observer.toml`` (:class:`ObserverConfig`).

    Parameters
    ----------
    kind : str
        A kind of :func:`~nanostage.compensators.space.tunable_kinds` that is not a
        Kalman observer.
    parameters : mapping
        ``{name: value}``, finite numbers.
    """

    kind: str
    parameters: dict[str, float]

    def __post_init__(self) -> None:
        from .space import tunable_kinds

        allowed = [k for k in tunable_kinds() if not _is_kalman(k)]
        if self.kind not in allowed:
            raise ValueError(
                f"kind must be one of {', '.join(allowed)} (the Kalman kinds use an [observer] "
                f"table), got {self.kind!r}"
            )
        if not isinstance(self.parameters, dict):
            raise ValueError(f"parameters must be a table, got {self.parameters!r}")
        values = {str(k): check.finite(str(k), v) for k, v in self.parameters.items()}
        object.__setattr__(self, "parameters", values)

    def build(self, stage: Any) -> Any:
        """The compensator designed on the nominal ``stage``.

        Parameters
        ----------
        stage : Stage
            The nominal model.

        Returns
        -------
        Compensator
            The kind's design with these parameters.
        """
        from .space import search_space

        space = search_space(self.kind, stage)
        got, want = set(self.parameters), set(space.names)
        if got != want:
            raise ValueError(
                f"[compensator] of kind {self.kind!r} needs the keys {', '.join(space.names)}, "
                f"got {', '.join(sorted(got)) or 'none'}"
            )
        return space.build(self.parameters)

    def to_dict(self) -> dict[str, Any]:
        """The ``[compensator]`` table as plain values.

        Returns
        -------
        dict
            ``{"compensator": {"kind": ..., name: value, ...}}``.
        """
        return {"compensator": {"kind": self.kind, **self.parameters}}

    @classmethod
    def from_dict(
        cls, data: dict[str, Any], source: str = "compensator config"
    ) -> CompensatorConfig:
        """Build from :meth:`to_dict`'s form.

        Parameters
        ----------
        data : dict
            A mapping with one ``compensator`` table.
        source : str
            Where the data came from, for error messages.

        Returns
        -------
        CompensatorConfig
            The validated configuration.
        """
        if sorted(data) != ["compensator"] or not isinstance(data["compensator"], dict):
            raise ValueError(f"{source}: expected one [compensator] table, got keys {sorted(data)}")
        table = dict(data["compensator"])
        if "kind" not in table:
            raise ValueError(f"{source}: [compensator] is missing kind")
        kind = table.pop("kind")
        try:
            return cls(kind, table)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{source}: [compensator] {exc}") from None

    def to_toml(self, path: str | Path | None = None) -> str:
        """The configuration as TOML; written atomically to ``path`` if given.

        Parameters
        ----------
        path : str or pathlib.Path, optional
            Destination file.

        Returns
        -------
        str
            The TOML text.
        """
        return _toml("compensator design", self.to_dict(), path)


def _toml(what: str, data: dict[str, Any], path: str | Path | None) -> str:
    text = f"# nanostage {what}, SI units (see nanostage.compensators.config)\n"
    text += tomli_w.dumps(data)
    if path is not None:
        atomic_write_text(path, text)
    return text


def _is_kalman(kind: str) -> bool:
    from ._base import registered

    return issubclass(registered()[kind], KalmanFrictionObserver)


def load_design(path: str | Path) -> ObserverConfig | CompensatorConfig:
    """Read an ``observer.toml`` or a ``compensator.toml``, whichever the file is.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    ObserverConfig or CompensatorConfig
        By its table, ``[observer]`` or ``[compensator]``.
    """
    data = read_toml(path)
    if "compensator" in data:
        return CompensatorConfig.from_dict(data, source=str(path))
    return ObserverConfig.from_dict(data, source=str(path))


def design_for(kind: str, stage: Any, design: ObserverConfig | CompensatorConfig) -> Any:
    """The compensator ``kind`` on the nominal ``stage`` with a file's design.

    A :class:`CompensatorConfig` must be of ``kind``. An :class:`ObserverConfig` gives a
    Kalman kind its ``Q`` and ``R``, and its R law when the law is the kind's own
    (the kind's default law otherwise: ``kalman`` a constant R, ``kalman-adaptive`` the
    paper's velocity-scaled law, ...).

    Parameters
    ----------
    kind : str
        A registered kind.
    stage : Stage
        The nominal model.
    design : ObserverConfig or CompensatorConfig
        What :func:`load_design` read.

    Returns
    -------
    Compensator
        The compensator.
    """
    from ._base import registered

    if isinstance(design, CompensatorConfig):
        if design.kind != kind:
            raise ValueError(f"the file designs a {design.kind!r} compensator, not {kind!r}")
        return design.build(stage)
    if kind not in registered() or not _is_kalman(kind):
        raise ValueError(
            f"an [observer] table tunes the Kalman kinds only, not {kind!r} (use a "
            "[compensator] table, from `nanostage tune --compensator KIND`)"
        )
    cls = registered()[kind]
    default = cls.for_stage(stage).r_schedule
    law = design.r_schedule if type(design.r_schedule) is type(default) else default
    return cls(
        stage.mass,
        stage.force_constant,
        stage.control_period,
        Q=np.array(design.Q),
        R=design.R,
        r_schedule=law,
    )
