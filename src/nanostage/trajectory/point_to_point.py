"""Time-optimal, jerk-limited, rest-to-rest point-to-point moves."""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from ._profile import Piecewise
from ._trajectory import (
    ACCELERATION_RANGE,
    JERK_RANGE,
    LENGTH_RANGE,
    VELOCITY_RANGE,
    Trajectory,
    end_inclusive_count,
    physical,
    time_grid,
)


def _profile(
    distance, max_velocity, max_acceleration, max_jerk, dwell, return_trip, origin_dwell
) -> Piecewise:
    """Validate the move's arguments and build its exact piecewise profile."""
    distance = check.finite("distance", distance, "m")
    if distance == 0.0:
        raise ValueError(f"distance must be != 0 m, got {distance!r}")
    physical("|distance|", abs(distance), LENGTH_RANGE, "m")
    limits = (
        physical(
            "max_velocity",
            check.positive("max_velocity", max_velocity, "m/s"),
            VELOCITY_RANGE,
            "m/s",
        ),
        physical(
            "max_acceleration",
            check.positive("max_acceleration", max_acceleration, "m/s^2"),
            ACCELERATION_RANGE,
            "m/s^2",
        ),
        physical("max_jerk", check.positive("max_jerk", max_jerk, "m/s^3"), JERK_RANGE, "m/s^3"),
    )
    dwell = check.nonnegative("dwell", dwell, "s")
    origin_dwell = check.nonnegative("origin_dwell", origin_dwell, "s")
    if not isinstance(return_trip, bool | np.bool_):
        raise ValueError(f"return_trip must be True or False, got {return_trip!r}")
    pieces: list[tuple] = [("rest", origin_dwell), ("move", distance, *limits), ("rest", dwell)]
    if return_trip:
        pieces += [("move", -distance, *limits), ("rest", origin_dwell)]
    return Piecewise.build(pieces)


def move_duration(
    distance: float,
    max_velocity: float,
    max_acceleration: float,
    max_jerk: float,
    dwell: float = 0.0,
    return_trip: bool = False,
    *,
    origin_dwell: float = 0.0,
) -> float:
    """Exact duration (s) of :func:`point_to_point` with these arguments, nothing sampled.

    Parameters
    ----------
    distance, max_velocity, max_acceleration, max_jerk, dwell, return_trip, origin_dwell
        As for :func:`point_to_point`.

    Returns
    -------
    float
        Moves and rests (s), the ``duration`` of the trajectory.

    Examples
    --------
    >>> from nanostage.trajectory import move_duration
    >>> round(move_duration(1e-2, 4e-4, 2e-3, 3e-4, dwell=5.0, return_trip=True), 6)
    59.618802
    """
    return _profile(
        distance, max_velocity, max_acceleration, max_jerk, dwell, return_trip, origin_dwell
    ).duration


def point_to_point(
    distance: float,
    max_velocity: float,
    max_acceleration: float,
    max_jerk: float,
    rate: float,
    dwell: float = 0.0,
    return_trip: bool = False,
    *,
    origin_dwell: float = 0.0,
) -> Trajectory:
    """Time-optimal jerk-limited move from rest at 0 to rest at ``distance``, sampled.

    The move is the seven-segment (double-S) profile with jerk ``+-max_jerk`` or 0,
    which is time-optimal for rest-to-rest motion under symmetric limits on velocity,
    acceleration and jerk [1]_; it is computed in closed form and agrees with ruckig
    [2]_ (same duration to ~1e-15 relative, see ``tests/test_trajectory.py``). Either
    limit may stay unreached: ``max_velocity`` on short moves, and ``max_acceleration``
    whenever ``max_velocity * max_jerk < max_acceleration**2`` (the peak acceleration is
    then ``sqrt(max_velocity * max_jerk)``) or the move is shorter than
    ``2 max_acceleration**3 / max_jerk**2``.

    Rests: the trajectory is, in order, ``origin_dwell`` at rest at 0, the move,
    ``dwell`` at rest at the target and, with ``return_trip``, the mirror move back to 0
    followed by ``origin_dwell`` again. So ``dwell`` is always time at the target and
    ``origin_dwell`` time at the origin (useful to let a controller or observer settle
    before the move and to watch the settling after the return); for a one-way move
    ``dwell`` is the hold after arrival.

    Parameters
    ----------
    distance : float
        Signed move length (m), ``|distance|`` in [1e-12, 1e3].
    max_velocity : float
        Velocity limit ``v_max`` (m/s), in [1e-12, 1e3].
    max_acceleration : float
        Acceleration limit ``a_max`` (m/s^2), in [1e-12, 1e6].
    max_jerk : float
        Jerk limit ``j_max`` (m/s^3), in [1e-12, 1e9].
    rate : float
        Sampling rate (Hz), > 0.
    dwell : float
        Rest at the target after arrival (s), >= 0.
    return_trip : bool
        If true, return to 0 after the dwell with the mirror-image move.
    origin_dwell : float
        Rest at 0 before the first move and, with ``return_trip``, after the return
        (s), >= 0.

    Returns
    -------
    Trajectory
        Samples at ``t_k = k / rate`` for ``k = 0 .. n - 1``, with the smallest ``n``
        such that ``t[-1] >= duration``; ``duration`` is the exact total time (moves and
        rests), not rounded to the grid, so the last sample is at rest at the final
        position. Jerk is piecewise constant and exact (right-continuous at the
        switches); position, velocity and acceleration are the exact piecewise
        polynomials at the sample times. ``evaluator`` gives the same at any time.

    Raises
    ------
    ValueError
        If an argument is out of its range (the physical ranges above: outside them the
        arithmetic of the move over- or underflows), or the trajectory would need more
        than :data:`~nanostage.trajectory.MAX_SAMPLES` (4e6) samples.

    References
    ----------
    .. [1] L. Biagiotti, C. Melchiorri, "Trajectory Planning for Automatic Machines and
       Robots", Springer, 2008, Sec. 3.4 (trajectory with double S velocity profile).
    .. [2] L. Berscheid, T. Kroeger, "Jerk-limited real-time trajectory generation with
       arbitrary target states", Robotics: Science and Systems, 2021 (ruckig).

    Examples
    --------
    The founding paper's 10 mm move with return; ``a_max`` is never reached since
    ``v_max j_max = 1.2e-7 < a_max**2 = 4e-6``:

    >>> from nanostage.trajectory import point_to_point
    >>> ref = point_to_point(1e-2, 4e-4, 2e-3, 3e-4, rate=1000.0, dwell=5.0, return_trip=True)
    >>> round(ref.duration, 6)  # 2 (D / v_max + 2 sqrt(v_max / j_max)) + dwell
    59.618802
    >>> x, v, a, j = ref.at((4e-4 / 3e-4) ** 0.5)  # end of the first jerk phase
    >>> round(float(a), 10)  # the peak, sqrt(v_max j_max)
    0.0003464102
    """
    rate = check.positive("rate", rate, "Hz")
    profile = _profile(
        distance, max_velocity, max_acceleration, max_jerk, dwell, return_trip, origin_dwell
    )
    duration = profile.duration
    n = end_inclusive_count(duration, rate, "point_to_point")
    t = time_grid(n, rate)
    x, v, a, j = profile.sample_grid(t)
    return Trajectory(t, x, v, a, j, duration=duration, rate=rate, evaluator=profile.evaluate)
