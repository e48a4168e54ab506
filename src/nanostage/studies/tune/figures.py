"""The convergence figure of the observer tuning (plotting only; nothing simulated)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Protocol


class Candidate(Protocol):
    """One evaluation of the search (:class:`~nanostage.studies.tune.Evaluation`)."""

    mean_nrmse_percent: float
    stable: bool


class SearchView(Protocol):
    """What the figure reads from a :class:`~nanostage.studies.tune.TuneResult`."""

    history: Sequence[Candidate]
    trajectories: tuple[str, ...]


def plot_convergence(result: SearchView):
    """Objective of every candidate and the best so far, over the evaluations.

    Parameters
    ----------
    result : TuneResult or SearchView
        A finished search.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    import matplotlib.pyplot as plt
    import numpy as np

    values = np.array([e.mean_nrmse_percent for e in result.history])
    stable = np.array([e.stable for e in result.history])
    index = np.arange(values.size)
    best = np.minimum.accumulate(np.where(stable, values, np.inf))
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    ax.semilogy(index[stable], values[stable], "o", ms=3, color="C0", label="candidate")
    if (~stable).any():
        ax.semilogy(
            index[~stable],
            values[~stable],
            "x",
            color="C3",
            label="unstable or outside the analysis bounds (skipped)",
        )
    ax.semilogy(index, best, "-", color="C1", label="best so far")
    ax.set_xlabel("evaluation")
    ax.set_ylabel("geometric-mean NRMSE (%)")
    what = getattr(result, "compensator", "kalman")
    what = "observer" if what == "kalman" else what
    ax.set_title(f"{what} tuning on {', '.join(result.trajectories)}")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return fig


def save_convergence(result: SearchView, path: Path) -> Path:
    """Write :func:`plot_convergence` as a PNG (110 dpi) and close the figure.

    Parameters
    ----------
    result : TuneResult or SearchView
        A finished search.
    path : pathlib.Path
        Destination PNG.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    import matplotlib.pyplot as plt

    fig = plot_convergence(result)
    try:
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)
    return Path(path)
