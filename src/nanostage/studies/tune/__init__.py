"""Tuning the observer's Q and adaptive-R law on the paper's trajectories (Nelder-Mead)."""

from .figures import plot_convergence
from .search import TRAJECTORY_SETS, Evaluation, TuneResult, tune, tuning_runs

__all__ = ["TRAJECTORY_SETS", "Evaluation", "TuneResult", "plot_convergence", "tune", "tuning_runs"]
