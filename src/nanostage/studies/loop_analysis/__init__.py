"""The loop analysis as a study of ``nanostage reproduce``: margins and sensitivities of
the PID alone and with the observers, on the nominal stage."""

from .study import LoopAnalysisResult, LoopAnalysisStudy, run_loop_analysis

__all__ = ["LoopAnalysisResult", "LoopAnalysisStudy", "run_loop_analysis"]
