"""Closed-loop simulation: the compiled multirate loop, its result object, long runs
streamed in chunks (:func:`simulate_to`) and the verdicts of a run."""

from .result import SIGNALS, SimulationResult
from .simulate import MAX_RESULT_SAMPLES, simulate
from .stream import MAX_STREAM_SAMPLES, StreamedRun, simulate_to
from .verdicts import Verdicts

__all__ = [
    "MAX_RESULT_SAMPLES",
    "MAX_STREAM_SAMPLES",
    "SIGNALS",
    "SimulationResult",
    "StreamedRun",
    "Verdicts",
    "simulate",
    "simulate_to",
]
