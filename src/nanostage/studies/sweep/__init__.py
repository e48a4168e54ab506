"""Robustness sweeps: Monte Carlo and grids over the plant's uncertain parameters.

The controller side is designed on the nominal stage; each sampled plant is run with every
compensator on every trajectory, in batches on any :class:`concurrent.futures.Executor`
(a Dask LocalCluster or cluster by default), resumably (``docs/sweeps.md``).
"""

from .analysis import summarize, worst_runs
from .distributions import Distribution
from .parameters import addressable, apply
from .runner import BatchResult, run_batch
from .sampling import noise_seed, plant_values
from .spec import SweepSpec, TrajectorySpec, from_dict, load
from .store import BatchStore, partial_dir
from .study import BatchesFailedError, SweepResult, run_sweep

__all__ = [
    "BatchResult",
    "BatchStore",
    "BatchesFailedError",
    "Distribution",
    "SweepResult",
    "SweepSpec",
    "TrajectorySpec",
    "addressable",
    "apply",
    "from_dict",
    "load",
    "noise_seed",
    "partial_dir",
    "plant_values",
    "run_batch",
    "run_sweep",
    "summarize",
    "worst_runs",
]
