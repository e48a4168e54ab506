"""Validate, run the compiled closed loop, wrap the result."""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from ..compensators import KalmanFrictionObserver
from ..control import PID, pid_init
from ..stage import Stage
from ..trajectory import Trajectory
from . import _loop
from .result import SimulationResult

#: the run stops as diverged when the error exceeds this (m) ...
RUNAWAY_MIN = 1e-3
#: ... or this many times the reference's range, whichever is larger
RUNAWAY_FACTOR = 10.0
#: consecutive time at the current limit that marks a run as saturated (s)
SATURATION_TIME = 0.1


def reference_at_control_rate(reference: Trajectory, control_rate: float) -> np.ndarray:
    """Sample the reference position at the control instants ``k / control_rate``.

    Uses the trajectory's exact evaluator (``Trajectory.at``) at every control instant
    up to its last sample.

    Parameters
    ----------
    reference : Trajectory
        Any trajectory (its own rate may differ).
    control_rate : float
        Control rate (Hz).

    Returns
    -------
    numpy.ndarray
        Reference positions (m), one per control period.
    """
    n = int(np.floor(reference.t[-1] * control_rate * (1 + 1e-12))) + 1
    if n < 2:
        raise ValueError(
            f"reference must span at least one control period ({1 / control_rate:g} s), "
            f"got {reference.t[-1]!r} s"
        )
    return reference.at(np.arange(n) / control_rate)[0]


def simulate(
    stage: Stage,
    reference: Trajectory,
    controller: PID,
    observer: KalmanFrictionObserver | None = None,
    seed: int = 0,
) -> SimulationResult:
    """Simulate the stage tracking ``reference`` under PID control, optionally with the
    Kalman friction observer fed forward.

    Compiled and multirate: the plant (friction model included) is integrated at
    ``stage.sensor_rate * stage.substeps``; the interferometer samples at
    ``stage.sensor_rate`` (noise, resolution, delay); the observer and PID run at
    ``stage.control_rate`` on the latest sample, and the DAC-quantised command is held
    over the control period. The observer predicts with the previous command and updates
    with the sample; the command is ``PID(e) + F_hat / k_A``. The run is deterministic for
    a given ``seed``. A diverging run stops cleanly with ``stable = False``.

    Parameters
    ----------
    stage : Stage
        The plant.
    reference : Trajectory
        Reference position; sampled at the control instants.
    controller : PID
        The feedback controller.
    observer : KalmanFrictionObserver, optional
        Friction observer; its period must be the stage's control period.
    seed : int
        Seed of the noise sources, 0 to 2**32 - 1.

    Returns
    -------
    SimulationResult
        Named signals at the control rate, metrics, ``stable`` with its reason.

    Examples
    --------
    >>> from nanostage import PID, Stage, simulate, sine
    >>> stage = Stage.default()
    >>> ref = sine(amplitude=2e-6, frequency=0.5, duration=0.2, rate=stage.control_rate)
    >>> result = simulate(stage, ref, PID.for_stage(stage))
    >>> result.stable
    True
    """
    if not isinstance(stage, Stage):
        raise ValueError(f"stage must be a nanostage.Stage, got {type(stage).__name__}")
    if not isinstance(reference, Trajectory):
        raise ValueError(
            f"reference must be a nanostage.Trajectory, got {type(reference).__name__}"
        )
    if not isinstance(controller, PID):
        raise ValueError(f"controller must be a nanostage.PID, got {type(controller).__name__}")
    if observer is not None:
        if not isinstance(observer, KalmanFrictionObserver):
            raise ValueError(
                f"observer must be a KalmanFrictionObserver or None, got {type(observer).__name__}"
            )
        if abs(observer.period - stage.control_period) > 1e-12 * stage.control_period:
            raise ValueError(
                f"observer period must equal the stage's control period "
                f"({stage.control_period!r} s), got {observer.period!r}"
            )
    seed = check.integer("seed", seed, 0, 2**32 - 1)

    ref = reference_at_control_rate(reference, stage.control_rate)
    T = stage.control_period
    friction = stage.friction
    fs = friction.initial_state()
    ps = pid_init()
    if observer is not None:
        oF, oB, oQ, r, d = observer.packed()
        x0, P0 = observer.init()
        x0[0] += ref[0]
        ox = x0 / d
        oP = P0 / np.outer(d, d)
    else:
        oF = oQ = oP = np.zeros((4, 4))
        oB = ox = d = np.ones(4)
        r = np.zeros(5)
    runaway = max(RUNAWAY_MIN, RUNAWAY_FACTOR * float(np.ptp(ref)))
    sat_limit = max(1, round(SATURATION_TIME / T))
    trace = np.zeros((ref.size, _loop.N_TRACE))
    status, n_done, n_sat = _loop.closed_loop(
        stage.pack(),
        (friction.code, friction.pack(), fs),
        (controller.pack(T), ps),
        (observer is not None, oF, oB, oQ, r, d, ox, oP),
        ref,
        np.random.default_rng(seed),
        (runaway, sat_limit),
        trace,
    )
    trace = trace[:n_done]
    reason = ""
    if status == _loop.DIVERGED:
        reason = f"diverged at t = {(n_done - 1) * T:.4f} s (non-finite state or runaway error)"
    elif status == _loop.SATURATED:
        reason = f"current saturated for more than {SATURATION_TIME:g} s"
    y = trace[:, _loop.T_Y]
    return SimulationResult(
        t=np.arange(n_done) * T,
        reference=trace[:, _loop.T_REF],
        position=trace[:, _loop.T_X],
        measured_position=y,
        error=trace[:, _loop.T_REF] - y,
        velocity=trace[:, _loop.T_V],
        current=trace[:, _loop.T_U],
        friction=trace[:, _loop.T_F],
        friction_estimate=trace[:, _loop.T_FHAT],
        innovation=trace[:, _loop.T_INNOV],
        stable=status == _loop.OK,
        reason=reason,
        saturated_fraction=n_sat / max(n_done, 1),
        metadata={"seed": seed, "observer": "none" if observer is None else "kalman"},
    )
