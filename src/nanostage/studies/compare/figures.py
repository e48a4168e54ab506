"""Figures of the comparison: NRMSE per compensator and trajectory, overlaid errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...report.plotting import new_figure, save_png
from .runs import CompareOutcome


def _label(o: CompareOutcome) -> str:
    c = o.case
    if c.trajectory == "linear":
        return "linear"
    return f"{c.frequency_hz:g} Hz\n{c.amplitude_m * 1e9:g} nm"


def nrmse_figure(outcomes: list[CompareOutcome], path: Path) -> Path:
    """NRMSE (%) per trajectory (x) and compensator (one marker line each), log scale.

    Parameters
    ----------
    outcomes : list of CompareOutcome
        Every run.
    path : pathlib.Path
        Destination PNG.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    kinds = list(dict.fromkeys(o.case.compensator for o in outcomes))
    labels = list(dict.fromkeys(_label(o) for o in outcomes))
    fig, axes = new_figure((max(7.0, 0.65 * len(labels) + 3.5), 4.6), 1, 1)
    ax = axes[0, 0]
    x = np.arange(len(labels))
    markers = "os^vD<>ph*Xd"
    for i, kind in enumerate(kinds):
        y = np.full(len(labels), np.nan)
        for o in outcomes:
            if o.case.compensator == kind:
                y[labels.index(_label(o))] = o.nrmse_percent if o.stable else np.nan
        ax.plot(x, y, marker=markers[i % len(markers)], lw=0.8, ms=5, label=kind)
    ax.set_yscale("log")
    ax.set_xticks(x, labels, fontsize=7)
    ax.set_ylabel("NRMSE (%)")
    ax.set_title("NRMSE per compensator and trajectory (unstable runs left out)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncols=2)
    return save_png(fig, path)


def error_figure(outcomes: list[CompareOutcome], path: Path) -> Path:
    """Tracking errors of the headline sine and the linear move, compensators overlaid.

    Parameters
    ----------
    outcomes : list of CompareOutcome
        Every run (only the kept ones are drawn).
    path : pathlib.Path
        Destination PNG.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    kept = [o for o in outcomes if o.t is not None]
    panels = list(dict.fromkeys(o.case.trajectory for o in kept))
    fig, axes = new_figure((9.0, 3.2 * max(1, len(panels))), max(1, len(panels)), 1)
    for row, traj in enumerate(panels):
        ax = axes[row, 0]
        for o in kept:
            if o.case.trajectory == traj:
                ax.plot(o.t, o.error * 1e9, lw=0.7, label=o.case.compensator)
        title = "linear move" if traj == "linear" else "sine 0.5 Hz / 2000 nm"
        ax.set_title(f"tracking error, {title}")
        ax.set_ylabel("error (nm)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncols=3)
    axes[-1, 0].set_xlabel("t (s)")
    return save_png(fig, path)
