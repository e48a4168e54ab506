"""Plotting helpers shared by the studies: thinning, tracking plots, pyplot-free PNGs.

Nothing here knows a study: the helpers draw arrays and simulation results they are
handed. Figures made with :func:`new_figure` are plain :class:`matplotlib.figure.Figure`
objects on an Agg canvas, never registered with pyplot: saving them leaves the user's
backend and pyplot's figure list alone, and :func:`save_png` releases each figure as soon
as it is written.
"""

from __future__ import annotations

import io
from pathlib import Path

from ..io import atomic_write_bytes

#: resolution of the PNGs written by :func:`save_png` (dots per inch)
DPI = 110


def envelope(t, y, max_points: int = 4000):
    """Thin a long time series for plotting, keeping every extreme.

    The samples are cut into ``max_points // 2`` equal runs; each run keeps its minimum
    and its maximum, in time order, so peaks survive exactly and the drawn envelope is
    the one of the full signal.

    Parameters
    ----------
    t, y : array_like
        Time and values, same length.
    max_points : int
        Most points returned (>= 4).

    Returns
    -------
    tuple of numpy.ndarray
        The thinned ``(t, y)``; the inputs themselves when already short enough.
    """
    import numpy as np

    t = np.asarray(t)
    y = np.asarray(y)
    if y.size <= max_points:
        return t, y
    runs = max(2, max_points // 2)
    size = y.size // runs
    body = y[: runs * size].reshape(runs, size)
    base = np.arange(runs) * size
    lo = base + body.argmin(axis=1)
    hi = base + body.argmax(axis=1)
    index = np.sort(np.concatenate((lo, hi, np.arange(runs * size, y.size))))
    return t[index], y[index]


def plot_tracking(result, axes=None):
    """Reference and measured position over time, and the tracking error below.

    Parameters
    ----------
    result : SimulationResult
        A closed-loop run.
    axes : sequence of matplotlib.axes.Axes, optional
        Two axes to draw into; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5), constrained_layout=True)
    else:
        fig = axes[0].figure
    ax_x, ax_e = axes
    ax_x.plot(*envelope(result.t, result.reference * 1e9), "k--", lw=1, label="reference")
    ax_x.plot(*envelope(result.t, result.measured_position * 1e9), lw=1, label="position")
    ax_x.set_ylabel("position (nm)")
    ax_x.legend(loc="upper right", fontsize=8)
    ax_x.grid(alpha=0.3)
    ax_e.plot(*envelope(result.t, result.error * 1e9), lw=0.8, color="C3")
    ax_e.set_ylabel("error (nm)")
    ax_e.set_xlabel("time (s)")
    ax_e.grid(alpha=0.3)
    title = result.metadata.get("label", "")
    if title:
        ax_x.set_title(title)
    return fig


def new_figure(figsize: tuple[float, float], rows: int, cols: int, **kwargs):
    """A pyplot-free figure on an Agg canvas and its axes grid.

    Margins are fixed in inches rather than found by a layout engine: the constrained
    layout measured every tick label twice and took half the rendering time.

    Parameters
    ----------
    figsize : tuple of float
        Width and height (inches).
    rows, cols : int
        Axes grid.
    **kwargs
        Passed to :meth:`matplotlib.figure.Figure.subplots` (``sharex``, ``gridspec_kw``).

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    axes : numpy.ndarray
        The axes, always two-dimensional.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    width, height = figsize
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False, **kwargs)
    fig.subplots_adjust(
        left=1.15 / width,
        right=1.0 - 0.75 / width,
        bottom=0.55 / height,
        top=1.0 - 0.45 / height,
        hspace=0.3,
        wspace=0.25,
    )
    return fig, axes


def save_png(fig, path: Path, dpi: int = DPI) -> Path:
    """Render ``fig`` to PNG, write it atomically and release the figure.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (cleared afterwards).
    path : pathlib.Path
        Destination PNG.
    dpi : int
        Resolution (dots per inch).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi)
    finally:
        # the figure is referenced by no registry: clearing drops its artists now
        fig.clear()
    return atomic_write_bytes(Path(path), buf.getvalue())
