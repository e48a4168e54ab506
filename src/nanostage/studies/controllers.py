"""The controllers the studies compare, as one type, and how each is built.

Every label is a :class:`Controller` (a :class:`enum.StrEnum`, so CSV and JSON output
show the plain strings ``"pid"``, ``"pid+kf"``, ``"pid+kf-adaptive"``).
:func:`build_controller` makes the PID and the compensator of a label from the NOMINAL
stage only; the plant that is simulated is the caller's business.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from typing import TYPE_CHECKING

# the compensators and the PID load at call time: the parsers of the command line read
# DEFAULT_BANDWIDTH_HZ and COMPENSATOR_KINDS from here without importing numba and SciPy
if TYPE_CHECKING:  # pragma: no cover
    from ..compensators import Compensator, ObserverConfig
    from ..control import PID
    from ..stage import Stage

#: PID crossover used for every run (Hz): see docs/calibration.md
DEFAULT_BANDWIDTH_HZ = 80.0

#: :func:`compensator_kinds` as the command line lists its choices before anything is
#: imported: ``"none"`` and the kinds :mod:`nanostage.compensators` registers, in order
#: (``tests/test_cli_latency.py`` holds the two equal; a new compensator adds its kind here)
COMPENSATOR_KINDS: tuple[str, ...] = (
    "none",
    "kalman",
    "kalman-adaptive",
    "kalman-reference",
    "kalman-mehra",
    "kalman-sage-husa",
    "dob",
    "eso",
    "feedforward",
    "feedforward+kalman",
)


class Controller(enum.StrEnum):
    """A controller of the founding paper's study.

    ``PID`` alone; ``PID_KF`` with the Kalman friction observer fed forward, constant R;
    ``PID_KF_ADAPTIVE`` with R scaled with the estimated velocity.
    """

    PID = "pid"
    PID_KF = "pid+kf"
    PID_KF_ADAPTIVE = "pid+kf-adaptive"


def build_controller(
    controller: Controller | str,
    nominal: Stage,
    bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ,
    *,
    config: ObserverConfig | None = None,
    adaptive: ObserverConfig | None = None,
    r_scale: float = 1.0,
    pid_options: Mapping[str, float] | None = None,
) -> tuple[PID, Compensator | None]:
    """The PID and the compensator (or None) of ``controller``, designed on ``nominal``.

    Parameters
    ----------
    controller : Controller or str
        The label, or a compensator kind of :func:`compensator_kinds` (``"dob"``,
        ``"eso"``, ...), designed by :func:`build_compensator`.
    nominal : Stage
        The stage the controller is designed on (mass, force constant, rates, delay).
    bandwidth_hz : float
        PID crossover (Hz), see :meth:`PID.for_stage`.
    config : ObserverConfig, optional
        Observer tuning with constant R; :meth:`KalmanFrictionObserver.paper` if omitted.
    adaptive : ObserverConfig, optional
        Observer tuning with velocity-scaled R; the paper's if omitted.
    r_scale : float
        Factor on the observer's base R (both schedules).
    pid_options : mapping, optional
        Further arguments of :meth:`PID.for_stage` (``integral_ratio``,
        ``phase_margin_deg``, ``nonlinear_gain``, ``nonlinear_width``), e.g. a preset's
        (:func:`nanostage.presets.load`).

    Returns
    -------
    pid : PID
        ``PID.for_stage(nominal, bandwidth_hz, **pid_options)``.
    compensator : Compensator or None
        None for :attr:`Controller.PID` and ``"none"``.
    """
    from ..compensators import KalmanFrictionObserver
    from ..control import PID

    pid = PID.for_stage(nominal, bandwidth_hz, **dict(pid_options or {}))
    if str(controller) not in {c.value for c in Controller}:
        # a registry kind ("dob", "eso", "feedforward", ...): its own design on nominal
        if r_scale != 1.0:
            raise ValueError(f"r_scale applies to {', '.join(Controller)} only, got {controller!r}")
        return pid, build_compensator(str(controller), nominal, config=config, adaptive=adaptive)
    label = Controller(controller)
    if label is Controller.PID:
        return pid, None
    is_adaptive = label is Controller.PID_KF_ADAPTIVE
    cfg = adaptive if is_adaptive else config
    if cfg is None:
        base = KalmanFrictionObserver.paper(nominal, adaptive=is_adaptive)
    else:
        base = cfg.build(nominal.mass, nominal.force_constant, nominal.control_period)
    if r_scale == 1.0:
        return pid, base
    return pid, KalmanFrictionObserver(
        base.mass,
        base.force_constant,
        base.period,
        Q=base.Q,
        R=base.R * r_scale,
        r_schedule=base.r_schedule,
    )


def compensator_kinds() -> tuple[str, ...]:
    """``"none"`` and every registered compensator kind, in registration order.

    Returns
    -------
    tuple of str
        The choices of ``--observer`` / ``--compensator`` and of ``nanostage compare``
        (:data:`COMPENSATOR_KINDS` lists them without importing the compensators).
    """
    from ..compensators import registered

    return ("none", *registered())


def build_compensator(
    kind: str,
    nominal: Stage,
    *,
    config: ObserverConfig | None = None,
    adaptive: ObserverConfig | None = None,
) -> Compensator | None:
    """The compensator of registry ``kind`` (None for ``"none"``), designed on ``nominal``.

    ``"kalman"`` and ``"kalman-adaptive"`` take their tuning from ``config`` and
    ``adaptive`` when given (an ``observer.toml``); every other kind is its class's
    :meth:`~nanostage.compensators.Compensator.for_stage` (DOB and ESO matched to the
    Kalman observer's bandwidth, the feedforward from the nominal friction model).

    Parameters
    ----------
    kind : str
        One of :func:`compensator_kinds`.
    nominal : Stage
        The design model.
    config, adaptive : ObserverConfig, optional
        Observer tunings for ``"kalman"`` and ``"kalman-adaptive"``.

    Returns
    -------
    Compensator or None
        The compensator.
    """
    from ..compensators import registered

    kinds = compensator_kinds()
    if kind not in kinds:
        raise ValueError(f"compensator must be one of {', '.join(kinds)}, got {kind!r}")
    if kind == "none":
        return None
    cfg = {"kalman": config, "kalman-adaptive": adaptive}.get(kind)
    if cfg is not None:
        return cfg.build(nominal.mass, nominal.force_constant, nominal.control_period)
    return registered()[kind].for_stage(nominal)
