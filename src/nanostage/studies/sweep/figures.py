"""The figures of a sweep (drawing only: the table, the summary and re-run traces in).

- ``nrmse_distribution.png``: the empirical CDF of the NRMSE of the stable runs, one
  line per compensator, one panel per trajectory, p95 marked;
- ``worst_cases.png``: the tracking error of each compensator's worst runs over time;
- ``sensitivity.png``: Spearman's rank correlation of the NRMSE with each parameter, per
  compensator (one panel per trajectory).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ...report.plotting import new_figure, save_png


def plot_distributions(
    table, summary: dict[str, Any], compensators, trajectories, path: Path
) -> Path:
    """Write ``nrmse_distribution.png``.

    Parameters
    ----------
    table : pyarrow.Table
        The runs.
    summary : dict
        :func:`~.analysis.summarize`'s result.
    compensators : sequence of str
        Compensator names.
    trajectories : sequence of str
        Trajectory names.
    path : pathlib.Path
        The PNG.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    nrmse = np.asarray(table.column("nrmse_percent").to_numpy(zero_copy_only=False), dtype=float)
    stable = np.asarray(table.column("stable").to_numpy(zero_copy_only=False), dtype=bool)
    comp = np.asarray(table.column("compensator").to_pylist(), dtype=object)
    traj = np.asarray(table.column("trajectory").to_pylist(), dtype=object)
    n = len(trajectories)
    fig, axes = new_figure((7.5, 3.4 * n), n, 1)
    for ax, t in zip(axes[:, 0], trajectories, strict=True):
        for i, c in enumerate(compensators):
            mask = (comp == c) & (traj == t)
            ok = np.sort(nrmse[mask & stable & np.isfinite(nrmse)])
            stats = summary["by_trajectory"][t][c]
            unstable = stats["unstable_fraction"] or 0.0
            if ok.size == 0:
                ax.plot([], [], color=f"C{i}", label=f"{c}: no stable run")
                continue
            # the CDF over ALL runs of the compensator: unstable runs never reach it
            y = np.arange(1, ok.size + 1) / max(mask.sum(), 1)
            ax.step(
                ok, y, where="post", color=f"C{i}", label=f"{c} (unstable {100 * unstable:.1f} %)"
            )
            p95 = stats["p95_nrmse_percent"]
            if p95 is not None:
                ax.axvline(p95, color=f"C{i}", ls=":", lw=1)
        ax.set_xscale("log")
        ax.set_ylim(0, 1.02)
        ax.set_xlabel("NRMSE (%), stable runs; dotted: p95")
        ax.set_ylabel("fraction of runs")
        ax.set_title(t, fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, loc="lower right")
    return save_png(fig, path)


def plot_worst(traces: dict[str, list[tuple[int, str, Any, float]]], path: Path) -> Path:
    """Write ``worst_cases.png``: the error of each compensator's worst runs.

    Parameters
    ----------
    traces : dict
        Compensator to ``[(run, label, result or None, start), ...]``, worst first.
    path : pathlib.Path
        The PNG.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    names = list(traces)
    fig, axes = new_figure((8.0, 2.8 * max(len(names), 1)), max(len(names), 1), 1)
    for ax, c in zip(axes[:, 0], names, strict=False):
        for j, (run, label, result, start) in enumerate(traces[c]):
            if result is None:
                ax.plot([], [], color=f"C{j}", label=f"run {run}: invalid plant")
                continue
            e = result.error * 1e9
            ax.plot(result.t, e, color=f"C{j}", lw=0.8, label=f"run {run}: {label}")
            if start > 0:
                ax.axvline(start, color="0.5", ls=":", lw=1)
        ax.set_ylabel("error (nm)")
        ax.set_title(f"{c}: worst runs", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("time (s); dotted: start of the metric window")
    return save_png(fig, path)


def plot_sensitivity(
    summary: dict[str, Any], parameters, compensators, trajectories, path: Path
) -> Path:
    """Write ``sensitivity.png``: Spearman's rho of the NRMSE per parameter.

    Parameters
    ----------
    summary : dict
        :func:`~.analysis.summarize`'s result.
    parameters : sequence of str
        Parameter names.
    compensators : sequence of str
        Compensator names.
    trajectories : sequence of str
        Trajectory names.
    path : pathlib.Path
        The PNG.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    params = list(parameters)
    n = len(trajectories)
    fig, axes = new_figure((7.5, max(2.2, 0.45 * len(params) * len(compensators) + 1.2) * n), n, 1)
    # room for the parameter names left of the bars
    fig.subplots_adjust(left=min(0.45, (0.6 + 0.075 * max(len(p) for p in params)) / 7.5))
    width = 0.8 / max(len(compensators), 1)
    y = np.arange(len(params))
    for ax, t in zip(axes[:, 0], trajectories, strict=True):
        for i, c in enumerate(compensators):
            rho = [summary["sensitivity"][t][c].get(p) for p in params]
            vals = np.array([np.nan if r is None else r for r in rho])
            ax.barh(
                y + (i - (len(compensators) - 1) / 2) * width,
                np.nan_to_num(vals),
                width,
                color=f"C{i}",
                label=c,
            )
        ax.set_yticks(y, params)
        ax.set_xlim(-1, 1)
        ax.axvline(0, color="0.3", lw=0.8)
        ax.set_xlabel("Spearman rank correlation of NRMSE with the parameter (stable runs)")
        ax.set_title(t, fontsize=10)
        ax.grid(alpha=0.3, axis="x")
        ax.legend(fontsize=8, loc="lower right")
    return save_png(fig, path)
