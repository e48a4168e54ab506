"""Constant versus velocity-scaled R at cruise speed, and the sliding-stability analysis."""

from .conditions import (
    Condition,
    default_conditions,
    friction_slope,
    one_ms_of_delay,
    stribeck_at_cruise,
)
from .cruise import (
    CRUISE_FRACTION,
    DEFAULT_DISTANCE_M,
    CruiseOutcome,
    cruise_move,
    cruise_window,
    dominant_frequency,
)
from .figures import CAPTION, FIGURE_NAME, plot_constant_r
from .sliding_stability import critical_negative_slope, sliding_loop_poles
from .study import ConstantRResult, ConstantRStudy, constant_r_study

__all__ = [
    "CAPTION",
    "CRUISE_FRACTION",
    "DEFAULT_DISTANCE_M",
    "FIGURE_NAME",
    "Condition",
    "ConstantRResult",
    "ConstantRStudy",
    "CruiseOutcome",
    "constant_r_study",
    "critical_negative_slope",
    "cruise_move",
    "cruise_window",
    "default_conditions",
    "dominant_frequency",
    "friction_slope",
    "one_ms_of_delay",
    "plot_constant_r",
    "sliding_loop_poles",
    "stribeck_at_cruise",
]
