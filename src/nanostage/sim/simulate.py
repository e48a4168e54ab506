"""Validate, run the compiled closed loop, wrap the result."""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from ..compensators import Compensator
from ..control import PID
from ..stage import Stage
from ..trajectory import Trajectory
from . import _loop
from ._runner import (  # noqa: F401  (the constants: re-exported where they always were)
    RUNAWAY_FACTOR,
    RUNAWAY_MIN,
    SATURATION_TIME,
    check_duration,
    check_reference,
    control_samples,
    prepare,
    reference_chunk,
)
from .result import SimulationResult
from .verdicts import verdicts_of

#: most control periods :func:`simulate` keeps in memory (11 float64 signals: 350 MB);
#: longer runs go through :func:`~nanostage.sim.simulate_to`, which streams
MAX_RESULT_SAMPLES = 4_000_000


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
    n = control_samples(reference, control_rate, None)
    return reference_chunk(reference, control_rate, 0, n)


def simulate(
    plant: Stage,
    reference: Trajectory,
    controller: PID,
    compensator: Compensator | None = None,
    seed: int = 0,
    *,
    duration: float | None = None,
    metric_start: float = 0.0,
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

    Every control period is kept in memory, at most :data:`MAX_RESULT_SAMPLES`
    (640 s at 6.25 kHz); :func:`~nanostage.sim.simulate_to` runs longer ones in chunks,
    streaming a (decimated) trace to a file, bit for bit the same run.

    Parameters
    ----------
    plant : Stage
        The simulated plant (its true parameters).
    reference : Trajectory
        Reference position; its exact closed form (``Trajectory.at``) is evaluated at
        the control instants, so its own sample rate may be lower than the control rate.
    controller : PID
        The feedback controller, designed on the nominal stage.
    compensator : Compensator, optional
        Friction compensator built from the nominal stage (e.g.
        :class:`~nanostage.compensators.KalmanFrictionObserver`); its period must be the
        plant's control period.
    seed : int
        Seed of the noise sources, 0 to 2**32 - 1.
    duration : float, optional
        Simulated time (s): the control instants ``k / control_rate <= duration``;
        ``reference.t[-1]`` if omitted.
    metric_start : float
        Start of the window of the verdicts ``limit_cycle`` and ``tracking`` (s), >= 0
        (see :mod:`nanostage.sim.verdicts`).

    Returns
    -------
    SimulationResult
        Named signals at the control rate, metrics, ``stable`` with its reason, the
        ``limit_cycle`` and ``tracking`` verdicts.

    Raises
    ------
    ValueError
        If an argument is out of range, or the run would exceed
        :data:`MAX_RESULT_SAMPLES` control periods.

    Examples
    --------
    >>> from nanostage import PID, Stage, simulate, sine
    >>> stage = Stage.default()
    >>> ref = sine(amplitude=2e-6, frequency=0.5, duration=0.2, rate=stage.control_rate)
    >>> result = simulate(stage, ref, PID.for_stage(stage))
    >>> result.stable, result.limit_cycle, result.tracking
    (True, False, True)
    """
    if not isinstance(plant, Stage):
        raise ValueError(f"plant must be a nanostage.Stage, got {type(plant).__name__}")
    check_reference(reference)
    duration = check_duration(duration)
    metric_start = check.nonnegative("metric_start", metric_start, "s")
    n = control_samples(reference, plant.control_rate, duration)
    if n > MAX_RESULT_SAMPLES:
        raise ValueError(
            f"simulate keeps every control period in memory: {n} periods "
            f"({n / plant.control_rate:.6g} s at {plant.control_rate:g} Hz) exceed its "
            f"limit of {MAX_RESULT_SAMPLES}; run it with nanostage.sim.simulate_to, which "
            "streams a decimated trace to a file"
        )
    ref = reference_chunk(reference, plant.control_rate, 0, n)
    run = prepare(
        plant, reference, controller, compensator, seed, n, float(ref[0]), float(np.ptp(ref))
    )
    trace = run.step(ref)
    n_done = run.done
    T = run.period
    t = np.arange(n_done) * T
    y = trace[:, _loop.T_Y]
    verdicts = verdicts_of(t, trace[:, _loop.T_REF], y, metric_start, T, run.threshold, n)
    return SimulationResult(
        t=t,
        reference=trace[:, _loop.T_REF],
        position=trace[:, _loop.T_X],
        measured_position=y,
        error=trace[:, _loop.T_REF] - y,
        velocity=trace[:, _loop.T_V],
        current=trace[:, _loop.T_U],
        friction=trace[:, _loop.T_F],
        friction_estimate=trace[:, _loop.T_FHAT],
        innovation=trace[:, _loop.T_INNOV],
        nis=trace[:, _loop.T_NIS],
        stable=run.stable,
        reason=run.reason(),
        saturated_fraction=run.saturated / max(n_done, 1),
        metadata=run.metadata(),
        limit_cycle=verdicts.limit_cycle,
        tracking=verdicts.tracking,
        metric_start=metric_start,
        verdict_threshold=run.threshold,
        planned_samples=n,
    )
