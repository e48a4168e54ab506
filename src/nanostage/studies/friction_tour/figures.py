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


def coinciding(curves: dict[str, np.ndarray], rtol: float = 1e-3) -> list[list[str]]:
    """Group curves that agree within ``rtol`` of the largest value at 99 % of the points.

    Parameters
    ----------
    curves : dict of str to numpy.ndarray
        Name to values on a common grid.
    rtol : float
        Largest difference, relative to the largest absolute value of all curves.

    Returns
    -------
    list of list of str
        The names, grouped (a curve alone is a group of one).
    """
    scale = max((float(np.max(np.abs(c))) for c in curves.values()), default=1.0) or 1.0
    groups: list[list[str]] = []
    for name, curve in curves.items():
        for group in groups:
            # all but 1 % of the points: at v = 0 the models take different values inside
            # their jump from -Fc to +Fc
            close = np.abs(curves[group[0]] - curve) <= rtol * scale
            if np.mean(close) >= 0.99:
                group.append(name)
                break
        else:
            groups.append([name])
    return groups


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
    groups = coinciding(tour.steady)
    styles = ("-", (0, (6, 3)), (0, (4, 2, 1, 2)), (0, (1, 1.5)))
    for i, names in enumerate(groups):
        ax_v.plot(
            tour.velocity * 1e3,
            tour.steady[names[0]],
            label=" = ".join(names),
            color=color[names[0]],
            ls=styles[i % len(styles)],
            lw=1.6,
        )
    ax_v.set_xlabel("velocity (mm/s)")
    ax_v.set_ylabel("steady-state friction (N)")
    ax_v.set_title("sliding regime")
    ax_v.grid(alpha=0.3)
    merged = len(groups) < len(tour.steady)
    ax_v.legend(
        fontsize=8,
        title="models on one line coincide (within 0.1 %, but at v = 0)" if merged else None,
        title_fontsize=7,
    )
    for name, force in tour.hysteresis.items():
        ax_x.plot(tour.displacement * 1e6, force, label=name, lw=1, color=color.get(name))
    ax_x.legend(fontsize=8, loc="lower right")
    ax_x.set_xlabel("displacement (µm)")
    ax_x.set_ylabel("friction (N)")
    ax_x.set_title("pre-sliding: reversals with an inner loop")
    ax_x.grid(alpha=0.3)
    return fig
