"""The controller side as python-control systems: the PID as the compiled step computes
it, and each compensator linearised at a stationary operating point.

:func:`compensator_system` is a :func:`functools.singledispatch` function: a new
compensator adds its linear form with ``@compensator_system.register(MyCompensator)``,
and every analysis, figure and command of :mod:`nanostage.analysis` takes it
(:func:`linear_kinds` lists the registry kinds that have one). Registered here:

- every Kalman kind at its stationary gain: constant R at ``R``; velocity- and
  reference-scaled R frozen at a chosen speed (the frozen-gain family); the
  innovation-adaptive laws (Mehra, Sage-Husa) at their nominal (prior) ``R``, the
  adaptive law frozen;
- the DOB and the ESO, linear observers: their packed kernel matrices as they are;
- the model feedforward: nothing from ``u`` or ``y`` (it acts from the reference, outside
  the loop: the loop is the PID's);
- feedforward + Kalman: the Kalman on the residual's form (the model's share comes from
  the reference).
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numpy as np

from ..compensators import (
    DisturbanceObserver,
    ExtendedStateObserver,
    FeedforwardKalman,
    KalmanFrictionObserver,
    ModelFeedforward,
    VelocityScaledR,
    registered,
)
from ..compensators._kernels import linear as _lin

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


def frozen_at_speed(compensator: Compensator | None) -> bool:
    """Whether the compensator's linear form depends on the speed: a Kalman observer (or
    the one on a feedforward's residual) with a velocity- or reference-scaled R."""
    observer = getattr(compensator, "observer", compensator)
    return isinstance(getattr(observer, "r_schedule", None), VelocityScaledR)


def r_factor(observer: KalmanFrictionObserver, speed: float) -> float:
    """The factor on ``R`` of the observer's schedule at ``speed`` (m/s): 1 for a constant
    R (and for the innovation-adaptive laws, frozen at their prior R),
    :meth:`VelocityScaledR.factor` for the velocity- and reference-scaled ones (their
    frozen value)."""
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
        :meth:`KalmanFrictionObserver.bandwidth_hz` at the frozen ``R`` for a Kalman
        observer (also the one on the residual of feedforward + Kalman), the DOB's and
        ESO's ``disturbance_bandwidth_hz()`` (the -3 dB frequency of force disturbance
        to estimate, :mod:`nanostage.compensators.bandwidth`: another definition than
        the Kalman's, the largest error-dynamics pole), NaN for the feedforward.
    """
    if isinstance(compensator, FeedforwardKalman):
        compensator = compensator.kalman
    if isinstance(compensator, KalmanFrictionObserver):
        return compensator.bandwidth_hz(compensator.R * r_factor(compensator, speed))
    if isinstance(compensator, (DisturbanceObserver, ExtendedStateObserver)):
        return float(compensator.disturbance_bandwidth_hz())
    value = getattr(compensator, "bandwidth_hz", None)
    return float(value()) if callable(value) else math.nan


def linear_observer(params: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(A, b_u, b_y, c, k_A)`` read back from the flat parameters of the compiled linear
    observer (:mod:`nanostage.compensators._kernels.linear`).

    Parameters
    ----------
    params : numpy.ndarray
        The kernel parameters (``pack()[1]`` of a DOB or an ESO).

    Returns
    -------
    tuple
        ``A`` (n x n), ``b_u``, ``b_y``, ``c`` (n,) and the force constant ``k_A``.
    """
    p = np.asarray(params, dtype=np.float64)
    n = int(p[_lin.P_N])
    bu, by, c, h, _ = _lin.layout(n)
    A = p[_lin.P_A : bu].reshape(n, n)
    return A, p[bu:by].copy(), p[by:c].copy(), p[c:h].copy(), float(p[_lin.P_KA])


@compensator_system.register(DisturbanceObserver)
@compensator_system.register(ExtendedStateObserver)
def _linear(compensator: Compensator, speed: float = 0.0) -> control.StateSpace:
    """The DOB and the ESO as the compiled kernel steps them (no schedule: ``speed`` unused).

    The kernel's step: ``o_k = A o_{k-1} + b_u u_{k-1} + b_y y_k``, ``u_ff,k = c o_k /
    k_A`` (positions relative to the first sample: an offset, no part of the small-signal
    map). With ``w_k = A o_{k-1} + b_u u_{k-1}`` as the state, ``o_k = w_k + b_y y_k`` and
    ``w_{k+1} = A w_k + b_u u_k + A b_y y_k``, ``u_ff,k = (c w_k + c b_y y_k) / k_A``.
    The matrices are those of the packed kernel parameters (:func:`linear_observer`).
    """
    import control as ct

    _, params, _ = compensator.pack(0.0)
    A, b_u, b_y, c, ka = linear_observer(params)
    return ct.ss(
        A,
        np.column_stack((b_u, A @ b_y)),
        (c / ka)[None, :],
        np.array([[0.0, float(c @ b_y) / ka]]),
        compensator.period,
        inputs=[COMMAND, MEASURED],
        outputs=[FEEDFORWARD],
        name=compensator.kind,
    )


@compensator_system.register(ModelFeedforward)
def _feedforward(compensator: ModelFeedforward, speed: float = 0.0) -> control.StateSpace:
    """The model feedforward: ``u_ff = (F_model(v_ref) + m a_ref) / k_A`` reads neither
    ``u`` nor ``y``; from the loop's side it is the zero map, the loop is the PID's (its
    reference path, the feedforward's effect on the tracking error, is no part of L, S,
    T or PS and is left out of ``E/R`` too)."""
    import control as ct

    return ct.ss(
        [],
        [],
        [],
        np.zeros((1, 2)),
        compensator.period,
        inputs=[COMMAND, MEASURED],
        outputs=[FEEDFORWARD],
        name=compensator.kind,
    )


@compensator_system.register(FeedforwardKalman)
def _feedforward_kalman(compensator: FeedforwardKalman, speed: float = 0.0) -> control.StateSpace:
    """Feedforward + Kalman: the observer on the residual, whose input ``u_{k-1} -
    F_model,k-1 / k_A`` differs from ``u`` by a signal of the reference only; its
    feedback form is the Kalman observer's at ``speed`` (:func:`compensator_system`)."""
    import control as ct

    inner = compensator_system(compensator.kalman, speed)
    return ct.ss(
        inner.A,
        inner.B,
        inner.C,
        inner.D,
        compensator.period,
        inputs=[COMMAND, MEASURED],
        outputs=[FEEDFORWARD],
        name=compensator.kind,
    )


def linear_kinds() -> tuple[str, ...]:
    """The registered compensator kinds with a linear form, in registration order.

    Returns
    -------
    tuple of str
        Kinds whose class :func:`compensator_system` dispatches to a registered form.
    """
    default = compensator_system.dispatch(object)
    return tuple(
        kind
        for kind, cls in registered().items()
        if compensator_system.dispatch(cls) is not default
    )
