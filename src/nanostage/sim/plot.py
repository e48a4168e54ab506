"""Drawing one closed-loop run: the tracking plot and min/max thinning of long traces.

Plotting only: both functions draw from the arrays they are handed and compute no physics.
A new tracking figure is pyplot-free (a plain Figure on an Agg canvas, margins fixed in
inches): no pyplot import and no constrained-layout pass, which measured every tick label
twice and took about half of its rendering time.
"""

from __future__ import annotations


def envelope(t, y, max_points: int = 4000):
    """Thin a long time series for plotting, keeping every extreme.

    The samples are cut into ``max_points // 2`` equal runs (and the shorter rest); each
    keeps its minimum and its maximum, in time order, so peaks survive exactly and the
    drawn envelope is the one of the full signal.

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
    parts = [lo, hi]
    tail = y[runs * size :]
    if tail.size:
        # the last, shorter run keeps its extremes too (not every one of its samples)
        parts.append(runs * size + np.unique([tail.argmin(), tail.argmax()]))
    index = np.unique(np.concatenate(parts))
    return t[index], y[index]


def plot_tracking(result, axes=None):
    """Reference and measured position over time, and the tracking error below.

    The part before ``result.metric_start`` (the start-up the metrics leave out) is
    shaded, the error axis is scaled to the metric window and the title gives the NRMSE
    over it.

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
    signals = {
        name: envelope(result.t, getattr(result, name))
        for name in ("reference", "measured_position", "error")
    }
    start = float(result.metric_start)
    try:
        nrmse = float(result.nrmse(start=start))
    except ValueError:
        nrmse = None
    return draw_tracking(
        signals, result.metadata.get("label", ""), axes, metric_start=start, nrmse_percent=nrmse
    )


def nrmse_text(value: float | None) -> str:
    """An NRMSE (%) in three significant digits: ``"0.587 %"``, ``"1.3e-05 %"``.

    Parameters
    ----------
    value : float or None
        The NRMSE in percent.

    Returns
    -------
    str
        The text, ``"n/a"`` for None or a non-finite value.
    """
    import math

    if value is None or not math.isfinite(value):
        return "n/a"
    return f"{value:.3g} %"


def _new_figure():
    """The tracking figure, 8 x 5.5 in, two axes sharing time, margins in inches."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    width, height = 8.0, 5.5
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 1, sharex=True)
    # room for the tick labels and axis labels, and for a two-line title on top
    fig.subplots_adjust(
        left=0.85 / width,
        right=1.0 - 0.15 / width,
        bottom=0.5 / height,
        top=1.0 - 0.5 / height,
        hspace=0.06,
    )
    return fig, axes


def _window_limit(t, e, start: float) -> float | None:
    """1.1 x the largest |error| at ``t >= start`` (None if there is none)."""
    import numpy as np

    t = np.asarray(t)
    e = np.asarray(e)
    w = (t >= start) & np.isfinite(e)
    if not np.any(w):
        return None
    peak = float(np.abs(e[w]).max())
    return 1.1 * peak if peak > 0 else None


def draw_tracking(
    signals,
    title: str = "",
    axes=None,
    *,
    metric_start: float = 0.0,
    nrmse_percent: float | None = None,
):
    """Draw the tracking plot from ``(t, value)`` pairs already thinned for plotting.

    Parameters
    ----------
    signals : dict
        ``reference``, ``measured_position`` and ``error`` to ``(t, value)`` in s and m
        (e.g. :func:`envelope` of each, or a streamed run's envelope).
    title : str
        Title of the upper axes ("" for none); the NRMSE is appended when given.
    axes : sequence of matplotlib.axes.Axes, optional
        Two axes to draw into; a new figure if omitted.
    metric_start : float
        Start of the metric window (s): the time before it is shaded and the error axis
        is scaled to the error after it (a start-up spike would flatten the rest).
    nrmse_percent : float, optional
        The NRMSE over the metric window, shown in the title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    if axes is None:
        fig, axes = _new_figure()
    else:
        fig = axes[0].figure
    ax_x, ax_e = axes
    t, r = signals["reference"]
    ax_x.plot(t, r * 1e9, "k--", lw=1, label="reference")
    t, y = signals["measured_position"]
    ax_x.plot(t, y * 1e9, lw=1, label="position")
    ax_x.set_ylabel("position (nm)")
    ax_x.legend(loc="upper right", fontsize=8)
    ax_x.grid(alpha=0.3)
    t, e = signals["error"]
    ax_e.plot(t, e * 1e9, lw=0.8, color="C3")
    ax_e.set_ylabel("error (nm)")
    ax_e.set_xlabel("time (s)")
    ax_e.grid(alpha=0.3)
    if metric_start > 0 and len(t):
        for ax in (ax_x, ax_e):
            ax.axvspan(float(t[0]), metric_start, color="0.88", zorder=0, lw=0)
            ax.axvline(metric_start, color="0.4", lw=0.8, ls=":")
        ax_e.text(
            metric_start,
            0.95,
            f"  metric window from {metric_start:g} s (start-up shaded)",
            transform=ax_e.get_xaxis_transform(),
            va="top",
            fontsize=8,
            color="0.3",
        )
        limit = _window_limit(t, e * 1e9, metric_start)
        if limit is not None:
            ax_e.set_ylim(-limit, limit)
        ax_e.set_xlim(float(t[0]), float(t[-1]))
    if nrmse_percent is not None:
        where = f" from t = {metric_start:g} s" if metric_start > 0 else ""
        title = (title + "\n" if title else "") + f"NRMSE {nrmse_text(nrmse_percent)}{where}"
    if title:
        ax_x.set_title(title, fontsize=10)
    return fig
