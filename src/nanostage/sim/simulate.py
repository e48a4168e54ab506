"""Validate, run the compiled closed loop, wrap the result."""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from ..compensators import Compensator
from ..compensators import _kernels as compensator_kernels
from ..compensators._base import pack_none
from ..control import PID, pid_init
from ..friction import _kernels as friction_kernels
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
    plant: Stage,
    reference: Trajectory,
    controller: PID,
    compensator: Compensator | None = None,
    seed: int = 0,
) -> SimulationResult:
    """Simulate the plant tracking ``reference`` under PID control, optionally with a
    friction compensator fed forward.

    The plant is not the model: ``controller`` and ``compensator`` are built from a
    nominal stage (``PID.for_stage(nominal)``, ``KalmanFrictionObserver.paper(nominal)``)
    and the loop's controller side reads only their parameters, never ``plant``'s, as on
    a real machine. Compiled and multirate: the plant (friction model included) is
    integrated at ``plant.sensor_rate * plant.substeps``; the interferometer samples at
    ``plant.sensor_rate`` (noise, resolution, delay); the compensator and PID run at
    ``plant.control_rate`` on the latest sample, and the DAC-quantised command is held
    over the control period. The compensator predicts with the previous command and
    updates with the sample; the command is ``PID(e) + F_hat / k_A``, ``k_A`` the
    compensator's own nominal force constant. The run is deterministic for a given
    ``seed``. A diverging run stops cleanly with ``stable = False``.

    Parameters
    ----------
    plant : Stage
        The simulated plant (its true parameters).
    reference : Trajectory
        Reference position; sampled at the control instants.
    controller : PID
        The feedback controller, designed on the nominal stage.
    compensator : Compensator, optional
        Friction compensator built from the nominal stage (e.g.
        :class:`~nanostage.compensators.KalmanFrictionObserver`); its period must be the
        plant's control period.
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
    if not isinstance(plant, Stage):
        raise ValueError(f"plant must be a nanostage.Stage, got {type(plant).__name__}")
    if not isinstance(reference, Trajectory):
        raise ValueError(
            f"reference must be a nanostage.Trajectory, got {type(reference).__name__}"
        )
    if not isinstance(controller, PID):
        raise ValueError(f"controller must be a nanostage.PID, got {type(controller).__name__}")
    if compensator is not None:
        if not isinstance(compensator, Compensator):
            raise ValueError(
                "compensator must be a nanostage.compensators.Compensator or None, "
                f"got {type(compensator).__name__}"
            )
        if abs(compensator.period - plant.control_period) > 1e-12 * plant.control_period:
            raise ValueError(
                f"compensator period must equal the plant's control period "
                f"({plant.control_period!r} s), got {compensator.period!r}"
            )
    friction = plant.friction
    if friction.code not in friction_kernels.CODES:
        raise ValueError(
            f"friction model {type(friction).__name__} has kernel code {friction.code!r}, "
            f"not one of {friction_kernels.CODES}"
        )
    seed = check.integer("seed", seed, 0, 2**32 - 1)

    ref = reference_at_control_rate(reference, plant.control_rate)
    T = plant.control_period
    if compensator is None:
        packed = pack_none()
    else:
        packed = compensator.pack(float(ref[0]))
        if packed[0] not in compensator_kernels.CODES:
            raise ValueError(
                f"compensator {type(compensator).__name__} packs kernel code {packed[0]!r}, "
                f"not one of {compensator_kernels.CODES}"
            )
    runaway = max(RUNAWAY_MIN, RUNAWAY_FACTOR * float(np.ptp(ref)))
    sat_limit = max(1, round(SATURATION_TIME / T))
    trace = np.zeros((ref.size, _loop.N_TRACE))
    status, n_done, n_sat = _loop.closed_loop(
        plant.pack(),
        (friction.code, friction.pack(), friction.initial_state()),
        (controller.pack(T), pid_init(), controller.output_limit),
        packed,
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
        metadata={"seed": seed, "observer": "none" if compensator is None else compensator.kind},
    )
