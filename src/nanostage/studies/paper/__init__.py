"""The founding paper's study: its runs as data, the reproduction, figures and verdicts."""

from .data import DEFAULT_BANDWIDTH_HZ, PAPER_RESULTS, PaperResult
from .runs import RunOutcome, RunSpec, linear_move, metric_start, paper_runs, run_one
from .schedule import PaperStudy, run_paper
from .study import Reproduction

__all__ = [
    "DEFAULT_BANDWIDTH_HZ",
    "PAPER_RESULTS",
    "PaperResult",
    "PaperStudy",
    "Reproduction",
    "RunOutcome",
    "RunSpec",
    "linear_move",
    "metric_start",
    "paper_runs",
    "run_one",
    "run_paper",
]
