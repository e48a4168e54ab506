"""Linear analysis of the sampled loop on python-control: loop gain ``L``, sensitivity
``S``, complementary sensitivity ``T``, process sensitivity ``PS`` (force disturbance to
position), margins (classical and disk), peaks, observer bandwidth.

Built from a NOMINAL stage, a PID and a compensator (its linear form at a stationary
operating point: :func:`compensator_system`, one registered function per kind, every
kind of the registry has one: :func:`linear_kinds`), with the
plant as the compiled loop samples it (:mod:`.plant`). ``docs/analysis.md`` says what is
computed, by which library, and how it is checked against the simulated loop.
"""

from .analysis import DEFAULT_SPEEDS, Analysis, analyze, loop_label
from .controllers import (
    compensator_system,
    kalman_gain,
    linear_kinds,
    linear_observer,
    observer_bandwidth_hz,
    pid_system,
)
from .loop import LoopSystems, analyze_loop, loop_systems
from .plant import continuous_plant, discrete_plant, presliding_stiffness
from .result import METRICS, LoopAnalysis

__all__ = [
    "DEFAULT_SPEEDS",
    "METRICS",
    "Analysis",
    "LoopAnalysis",
    "LoopSystems",
    "analyze",
    "analyze_loop",
    "compensator_system",
    "continuous_plant",
    "discrete_plant",
    "kalman_gain",
    "linear_kinds",
    "linear_observer",
    "loop_label",
    "loop_systems",
    "observer_bandwidth_hz",
    "pid_system",
    "presliding_stiffness",
]
