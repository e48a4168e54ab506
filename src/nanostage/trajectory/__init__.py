"""Reference trajectories sampled on a uniform grid, in SI units.

=====================  ===============================================================
generator              reference
=====================  ===============================================================
``sine``               ``a sin(2 pi f t)`` with analytic velocity, acceleration, jerk
``point_to_point``     time-optimal jerk-limited rest-to-rest move (double S), with an
                       optional dwell and return trip; closed form checked vs ruckig
=====================  ===============================================================

Both return a :class:`Trajectory` holding ``t``, ``position``, ``velocity``,
``acceleration`` and ``jerk``, its ``duration`` and ``rate``, with ``.at(t)`` (the exact
closed form between samples) and ``.plot()``.
"""

from ._trajectory import MAX_SAMPLES, Trajectory  # noqa: F401  (MAX_SAMPLES: the cap)
from .point_to_point import move_duration, point_to_point
from .sine import sine

__all__ = ["Trajectory", "move_duration", "point_to_point", "sine"]
