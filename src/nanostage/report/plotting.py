"""Plotting helpers shared by the studies: pyplot-free figures and atomic PNGs.

Nothing here knows a study. (Min/max thinning and the tracking plot of one run live with
the run, in :mod:`nanostage.sim.plot`.) Figures made with :func:`new_figure` are plain
:class:`matplotlib.figure.Figure` objects on an Agg canvas, never registered with pyplot:
saving them leaves the user's backend and pyplot's figure list alone, and :func:`save_png`
releases each figure as soon as it is written.
"""

from __future__ import annotations

import io
from pathlib import Path

from ..io import atomic_write_bytes

#: resolution of the PNGs written by :func:`save_png` (dots per inch)
DPI = 110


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


def png_bytes(fig, dpi: int = DPI) -> bytes:
    """Render ``fig`` to PNG and release the figure.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (its axes are removed afterwards).
    dpi : int
        Resolution (dots per inch).

    Returns
    -------
    bytes
        The PNG file's content (what ``fig.savefig(path, dpi=dpi)`` writes).
    """
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi)
    finally:
        # the figure is referenced by no registry: taking its axes off drops its artists
        # (fig.clear() would also rebuild every axes' ticks first, 40 ms a figure)
        for ax in tuple(fig.axes):
            fig.delaxes(ax)
    return buf.getvalue()


def save_png(fig, path: Path, dpi: int = DPI) -> Path:
    """Render ``fig`` to PNG (:func:`png_bytes`), write it atomically and release the
    figure.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (its axes are removed afterwards).
    path : pathlib.Path
        Destination PNG.
    dpi : int
        Resolution (dots per inch).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    return atomic_write_bytes(Path(path), png_bytes(fig, dpi))
