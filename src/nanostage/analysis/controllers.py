"""The controller side as python-control systems: the PID as the compiled step computes
it, and each compensator linearised at a stationary operating point.

:func:`compensator_system` is a :func:`functools.singledispatch` function: a new
compensator (a disturbance observer, an ESO, a feedforward) adds its linear form with
``@compensator_system.register(MyCompensator)`` beside its class, and every analysis,
figure and command of :mod:`nanostage.analysis` takes it.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numpy as np

from ..compensators import KalmanFrictionObserver, VelocityScaledR

if TYPE_CHECKING:  # pragma: no cover
    import control

    from ..compensators import Compensator
    from ..control import PID

#: signal names of the controller blocks
ERROR, PID_OUT, COMMAND, FEEDFORWARD, MEASURED = "e", "u_pid", "u", "u_ff", "y"


def pid_system(pid: PID, period: float) -> control.TransferFunction:
    """The small-signal PID (``g(e) = 1``, no saturation) as the compiled step computes it.

    ``u = kp e + I + D`` with ``I_k = I_{k-1} + ki T e_k`` (backward Euler) and
    ``D_k = ((2 tau - T) D_{k-1} + 2 kd (e_k - e_{k-1})) / (2 tau + T)`` (Tustin), i.e.

    ``C(z) = kp + ki T z / (z - 1) + 2 kd (z - 1) / ((2 tau + T) z - (2 tau - T))``.

    Parameters
    ----------
    pid : PID
        The controller.
    period : float
        Control period ``T`` (s).

    Returns
    -------
    control.TransferFunction
        ``e -> u_pid`` with ``dt = T``.
    """
    import control as ct

    kp, ki, kd, T, tau = pid.pack(period)[:5]
    T = float(T)
    z = ct.tf([1.0, 0.0], [1.0], T)
    C = kp + ki * T * z / (z - 1) + 2 * kd * (z - 1) / ((2 * tau + T) * z - (2 * tau - T))
    return ct.tf(C.num, C.den, T, inputs=[ERROR], outputs=[PID_OUT], name="pid")


def kalman_gain(observer: KalmanFrictionObserver, R: float) -> np.ndarray:
    """Stationary Kalman gain of the observer for measurement variance ``R`` (m^2).

    The prior covariance solves the filtering DARE ``P = F P F' - F P H' (H P H' + R)^-1
    H P F' + Q``; ``K = P H' / (H P H' + R)``. It is the observer's own
    :meth:`KalmanFrictionObserver.steady_state_gain` (structure-preserving doubling):
    scipy.linalg.solve_discrete_are fails on the paper's tuning in the observer's
    ``sqrt(diag(Q))`` scaling ("Failed to find a finite solution": the covariances span
    some 20 decades there) and agrees with it to 1e-6 in coordinates scaled by the
    stationary standard deviations (``tests/test_analysis.py``).

    Parameters
    ----------
    observer : KalmanFrictionObserver
        The observer (its ``F``, ``Q``).
    R : float
        Measurement variance (m^2), > 0.

    Returns
    -------
    numpy.ndarray
        Gain ``K`` (4,) in SI (``x += K (z - x-)``).
    """
    return observer.steady_state_gain(R)


def r_factor(observer: KalmanFrictionObserver, speed: float) -> float:
    """The factor on ``R`` of the observer's schedule at ``speed`` (m/s): 1 for a constant
    R, :meth:`VelocityScaledR.factor` for the velocity-scaled one (its frozen value)."""
    schedule = observer.r_schedule
    if isinstance(schedule, VelocityScaledR):
        return float(schedule.factor(speed))
    return 1.0


@functools.singledispatch
def compensator_system(compensator: Compensator, speed: float = 0.0) -> control.StateSpace:
    """The compensator linearised at steady motion at ``speed``: inputs ``[u, y]``, output
    the feedforward current ``u_ff``.

    Parameters
    ----------
    compensator : Compensator
        A registered compensator with a linear form.
    speed : float
        Steady speed (m/s) at which a schedule is frozen.

    Returns
    -------
    control.StateSpace
        Discrete at the compensator's period; inputs ``u`` (the command, A) and ``y`` (the
        sample, m), output ``u_ff`` (A).
    """
    raise ValueError(
        f"no linear form of the compensator {type(compensator).__name__} is registered "
        "(nanostage.analysis.compensator_system.register)"
    )


@compensator_system.register(KalmanFrictionObserver)
def _kalman(compensator: KalmanFrictionObserver, speed: float = 0.0) -> control.StateSpace:
    """The Kalman friction observer at its stationary gain, ``R`` frozen at ``speed``.

    The loop's step: ``x-_k = F x_{k-1} + B u_{k-1}``, ``x_k = x-_k + K (y_k - H x-_k)``,
    ``u_ff,k = F_hat_k / k_A``. With ``zeta_k = (I - K H) x-_k`` as the state,
    ``x_k = zeta_k + K y_k`` and
    ``zeta_{k+1} = (I - K H) (F zeta_k + F K y_k + B u_k)``,
    ``u_ff,k = e_F' (zeta_k + K y_k) / k_A`` (``e_F`` picks ``F_hat``, ``k_A`` the
    observer's own nominal force constant).
    """
    import control as ct

    K = kalman_gain(compensator, compensator.R * r_factor(compensator, speed))
    F, B = np.asarray(compensator.F), np.asarray(compensator.B)
    IKH = np.eye(4) - np.outer(K, [1.0, 0.0, 0.0, 0.0])
    A = IKH @ F
    Bm = np.column_stack((IKH @ B, IKH @ F @ K))
    C = np.zeros((1, 4))
    C[0, 2] = 1.0 / compensator.force_constant
    D = np.array([[0.0, K[2] / compensator.force_constant]])
    return ct.ss(
        A,
        Bm,
        C,
        D,
        compensator.period,
        inputs=[COMMAND, MEASURED],
        outputs=[FEEDFORWARD],
        name=compensator.kind,
    )


def observer_bandwidth_hz(compensator: Compensator, speed: float = 0.0) -> float:
    """The compensator's bandwidth (Hz) at ``speed``.

    Parameters
    ----------
    compensator : Compensator
        The compensator.
    speed : float
        Speed (m/s) at which a velocity schedule is frozen.

    Returns
    -------
    float
        :meth:`KalmanFrictionObserver.bandwidth_hz` at the frozen ``R`` for the Kalman
        observer, the kind's own ``bandwidth_hz()`` where it has one, NaN otherwise.
    """
    if isinstance(compensator, KalmanFrictionObserver):
        return compensator.bandwidth_hz(compensator.R * r_factor(compensator, speed))
    value = getattr(compensator, "bandwidth_hz", None)
    return float(value()) if callable(value) else math.nan
