"""The friction tour's figure (plotting only; nothing simulated)."""

from __future__ import annotations

from typing import Protocol

import numpy as np


class TourView(Protocol):
    """What the figure reads from a :class:`~nanostage.studies.friction_tour.FrictionTour`."""

    velocity: np.ndarray
    steady: dict[str, np.ndarray]
    displacement: np.ndarray
    hysteresis: dict[str, np.ndarray]


def plot_friction_tour(tour: TourView):
    """Steady-state friction curves beside the pre-sliding hysteresis loops.

    Parameters
    ----------
    tour : FrictionTour or TourView
        The computed tour.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels: friction vs velocity, friction vs displacement.
    """
    import matplotlib.pyplot as plt

    fig, (ax_v, ax_x) = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    color = {name: f"C{i}" for i, name in enumerate(tour.steady)}
    for name, curve in tour.steady.items():
        ax_v.plot(tour.velocity * 1e3, curve, label=name, color=color[name])
    ax_v.set_xlabel("velocity (mm/s)")
    ax_v.set_ylabel("steady-state friction (N)")
    ax_v.set_title("sliding regime")
    ax_v.grid(alpha=0.3)
    ax_v.legend(fontsize=8)
    for name, force in tour.hysteresis.items():
        ax_x.plot(tour.displacement * 1e6, force, label=name, lw=1, color=color.get(name))
    ax_x.legend(fontsize=8, loc="lower right")
    ax_x.set_xlabel("displacement (µm)")
    ax_x.set_ylabel("friction (N)")
    ax_x.set_title("pre-sliding: reversals with an inner loop")
    ax_x.grid(alpha=0.3)
    return fig
