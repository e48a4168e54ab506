"""Figures of measured data: friction estimates, identification fits, cross-validation.

Plotting never computes physics: every curve comes from a result object (an estimate, a
fit, a validation); the only evaluation here is of an identified model's steady-state
curve on a grid for display. A :class:`~nanostage.identify.estimate.FrictionEstimate`
draws itself through this module (``.plot()``), so the estimate is taken as it comes,
without importing its class.

The figures are pyplot-free (:func:`nanostage.report.plotting.new_figure`: a plain Figure
on an Agg canvas with margins fixed in inches): no pyplot import, no constrained-layout
pass measuring every tick label twice, nothing left open in pyplot's figure list.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .crossval import Validation
    from .fit_result import FitResult
    from .idim import IDIMResult

MAX_POINTS = 6000  # scatter points per series (evenly thinned beyond)
REVERSAL_WINDOW_S = 0.05
#: titles at the top of their axes, given: matplotlib places an unplaced title by measuring
#: the axes' tick labels for any on the top side (9 % of the Python calls of drawing the
#: validation figure); these figures have none there, so the title ends where it would have
#: (the same PNG bytes, compared with ``cmp``)
TITLE_Y = 1.0


def _thin(n: int, limit: int = MAX_POINTS) -> slice:
    return slice(None, None, max(1, -(-n // limit)))


def _axes(ax, figsize=(6.5, 4.5)):
    if ax is None:
        from ..report.plotting import new_figure

        fig, axes = new_figure(figsize, 1, 1)
        return fig, axes[0, 0]
    return ax.figure, ax


def plot_stribeck(est, fits: dict[str, FitResult] | None = None, ax=None):
    """Friction versus velocity as measured (the Stribeck curve), fits overlaid.

    Parameters
    ----------
    est : FrictionEstimate
        The estimate; smoothed (and, lighter, filtered) friction against velocity.
    fits : dict of str to FitResult, optional
        Identified models whose steady-state curve (plus offset) is drawn.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig, ax = _axes(ax)
    s = _thin(est.log.n_samples)
    ax.plot(
        est.velocity_filtered[s] * 1e3,
        est.friction_filtered[s],
        ".",
        ms=1.5,
        color="0.7",
        label="observer (causal)",
        rasterized=True,
    )
    ax.plot(
        est.velocity_smoothed[s] * 1e3,
        est.friction_smoothed[s],
        ".",
        ms=1.5,
        color="C0",
        label="RTS smoother",
        rasterized=True,
    )
    title = None
    if fits:
        vmax = float(np.abs(est.velocity_smoothed).max())
        v = np.linspace(-vmax, vmax, 801)
        curves = {name: fit.friction.steady_state(v) + fit.offset for name, fit in fits.items()}
        # fits that agree would hide one another: distinct dashes, drawn widest first
        styles = ("-", (0, (6, 3)), (0, (4, 2, 1, 2)), (0, (1, 1.5)))
        widths = (3.2, 2.4, 1.8, 1.3)
        for i, (name, curve) in enumerate(curves.items()):
            ax.plot(
                v * 1e3,
                curve,
                ls=styles[i % len(styles)],
                lw=widths[i % len(widths)],
                color=f"C{i + 1}",
                label=f"{name} fit",
            )
        stack = np.array(list(curves.values()))
        # away from v = 0, where every model jumps between -Fc and +Fc
        away = np.abs(v) > 0.02 * vmax
        spread = float(np.ptp(stack[:, away], axis=0).max()) if len(curves) > 1 else 0.0
        span = float(np.ptp(est.friction_smoothed)) or 1.0
        if len(curves) > 1 and spread < 0.02 * span:
            title = f"the {len(curves)} fits coincide (within {spread:.2g} N)"
    ax.set_xlabel("velocity (mm/s)")
    ax.set_ylabel("friction (N)")
    ax.set_title("friction vs velocity", y=TITLE_Y)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, markerscale=6, title=title, title_fontsize=8)
    return fig


def plot_presliding(est, ax=None, window: float = REVERSAL_WINDOW_S):
    """Smoothed friction versus displacement from each velocity reversal.

    Parameters
    ----------
    est : FrictionEstimate
        The estimate.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure if omitted.
    window : float
        Time before and after each reversal that is drawn (s).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (a note in the axes when the log has no reversal).
    """
    fig, ax = _axes(ax)
    rev = est.reversals()
    w = max(2, round(window / est.log.period))
    x = est.result.smoothed[:, 0]
    v = est.result.smoothed[:, 1]
    F = est.friction_smoothed
    t = est.time
    reach = []
    for j, r in enumerate(rev):
        a, b = max(r - w, 0), min(r + w + 1, x.size)
        after = F[r:b]
        direction = "to +" if v[min(r + 1, x.size - 1)] > 0 else "to -"
        ax.plot(
            (x[a:b] - x[r]) * 1e6,
            F[a:b],
            lw=1.0,
            color=f"C{j % 10}",
            label=f"reversal at t = {t[r]:.3g} s ({direction})",
        )
        # half-way distance: where the friction crosses the middle between its sliding
        # level before the reversal (F[a]) and after it (F[b-1])
        middle = 0.5 * (F[a] + F[b - 1])
        crossed = np.nonzero(np.sign(after - middle) != np.sign(after[0] - middle))[0]
        if after.size > 1 and F[a] != F[b - 1] and crossed.size:
            reach.append(abs(x[r + crossed[0]] - x[r]))
    if rev.size == 0:
        ax.text(0.5, 0.5, "no velocity reversal in the log", ha="center", transform=ax.transAxes)
    zoom = ""
    if reach:
        # zoom on the transition: 10x the longest half-way distance each side, at least
        # the motion of 5 samples after a reversal (the log's resolution there)
        steps = [abs(x[min(r + 5, x.size - 1)] - x[r]) for r in rev]
        lim = max(10e6 * max(reach), 1e6 * max(steps))
        ax.set_xlim(-lim, lim)
        zoom = f"; zoom ±{lim:.3g} µm: 10x where the friction is half-way between its levels"
    ax.set_xlabel("displacement from the reversal (µm)")
    ax.set_ylabel("friction (N)")
    ax.set_title(
        f"pre-sliding around {rev.size} reversals (±{window * 1e3:g} ms)", fontsize=10, y=TITLE_Y
    )
    if zoom:
        ax.text(0.01, 0.01, zoom[2:], transform=ax.transAxes, fontsize=7, color="0.35")
    ax.grid(alpha=0.3)
    if rev.size and rev.size <= 12:
        ax.legend(fontsize=7, loc="upper left")
    return fig


def plot_friction_time(est, ax=None):
    """Friction over time: observer, smoother with its 2-sigma band, and drive force.

    Parameters
    ----------
    est : FrictionEstimate
        The estimate.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig, ax = _axes(ax, figsize=(10, 4))
    t = est.time
    ax.plot(t, est.applied_force, lw=0.5, color="0.75", label="drive force")
    ax.plot(t, est.friction_filtered, lw=0.7, color="C1", label="observer (causal)")
    ax.plot(t, est.friction_smoothed, lw=0.7, color="C0", label="RTS smoother")
    band = 2 * est.friction_smoothed_std
    ax.fill_between(
        t,
        est.friction_smoothed - band,
        est.friction_smoothed + band,
        color="C0",
        alpha=0.25,
        lw=0,
        label="smoother ±2 std",
    )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("force (N)")
    ax.set_title("estimated friction over time", y=TITLE_Y)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=4)
    return fig


def plot_estimate(est):
    """The three views of an estimate in one figure.

    Parameters
    ----------
    est : FrictionEstimate
        The estimate.

    Returns
    -------
    matplotlib.figure.Figure
        Friction over time (top), versus velocity and versus displacement (bottom).
    """
    from ..report.plotting import new_figure

    fig, axes = new_figure((11, 8), 1, 1)
    fig.delaxes(axes[0, 0])  # the fixed margins of new_figure, a grid of its own
    grid = fig.add_gridspec(2, 2, hspace=0.3, wspace=0.25)
    plot_friction_time(est, fig.add_subplot(grid[0, :]))
    plot_stribeck(est, ax=fig.add_subplot(grid[1, 0]))
    plot_presliding(est, ax=fig.add_subplot(grid[1, 1]))
    return fig


def plot_idim(idim: IDIMResult):
    """Measured force against the IDIM-LS model over time, and the residual.

    Parameters
    ----------
    idim : IDIMResult
        The identification.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels sharing the time axis.
    """
    from ..report.plotting import new_figure

    fig, axes = new_figure((10, 6), 2, 1, sharex=True)
    a, b = axes[:, 0]
    a.plot(idim.time, idim.force, lw=0.6, color="0.5", label="measured")
    a.plot(idim.time, idim.predicted, lw=0.8, color="C0", label="IDIM-LS model")
    a.set_ylabel("force (N)")
    v = idim.values
    a.set_title(
        f"IDIM-LS: M = {v['mass_kg']:.4g} kg, Fv = {v['viscous_n_s_per_m']:.4g} N s/m, "
        f"Fc = {v['coulomb_force_n']:.4g} N, offset = {v['offset_n']:.3g} N "
        f"(cutoff {idim.cutoff_hz:.3g} Hz)",
        y=TITLE_Y,
    )
    a.legend(fontsize=8)
    a.grid(alpha=0.3)
    r = np.where(idim.used, idim.force - idim.predicted, np.nan)
    b.plot(idim.time, r, lw=0.5, color="C3")
    b.set_xlabel("time (s)")
    b.set_ylabel("residual (N)")
    b.set_title(
        f"residual over the {idim.n_used} samples used, RMS {idim.rms_residual:.3g} N", y=TITLE_Y
    )
    b.grid(alpha=0.3)
    return fig


def plot_dynamic_fit(fit: FitResult, ax=None):
    """Smoothed friction and a dynamic model's simulated friction over time.

    Parameters
    ----------
    fit : FitResult
        A LuGre or GMS fit (one with times).
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig, ax = _axes(ax, figsize=(10, 4))
    t = fit.time if fit.time is not None else np.arange(fit.data.size)
    ax.plot(t, fit.data, lw=0.6, color="0.5", label="smoothed friction")
    ax.plot(t, fit.model, lw=0.8, color="C2", label=f"{fit.name} simulated")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("friction (N)")
    ax.set_title(f"{fit.name}: RMS residual {fit.rms_residual:.3g} N", y=TITLE_Y)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def plot_validation(validations: dict[str, Validation]):
    """Measured force of the validation log against each model's prediction.

    Parameters
    ----------
    validations : dict of str to Validation
        Cross-validations by model name.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per model.
    """
    from ..report.plotting import new_figure

    n = max(len(validations), 1)
    fig, axes = new_figure((10, 2.6 * n), n, 1, sharex=True)
    for ax, (name, val) in zip(axes[:, 0], validations.items(), strict=False):
        ax.plot(val.time, val.measured, lw=0.6, color="0.5", label="measured")
        ax.plot(val.time, val.predicted, lw=0.7, color="C0", label="predicted")
        ax.set_title(
            f"{name}: RMS error {val.rms_error:.3g} N, relative error "
            f"{100 * val.relative_error:.2f} %",
            fontsize=9,
            y=TITLE_Y,
        )
        ax.set_ylabel("force (N)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[-1, 0].set_xlabel("time (s)")
    return fig
