"""The paper study's figure of the compensators run beside the paper's controllers
(``nanostage reproduce --compensators``): drawn from what the study holds, nothing
simulated."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...report.plotting import new_figure, save_png
from ..controllers import Controller
from . import data
from .runs import StudyView, metric_start

#: figure name -> caption, for the report
COMPENSATOR_CAPTIONS = {
    "compensators": (
        "The compensators beside the paper's controllers, each with the same PID: NRMSE on "
        "every sine of the paper's grid (left; frequency / amplitude), NRMSE of the linear "
        "move (middle) and the tracking error on the 0.5 Hz / 2000 nm sine after its "
        "start-up period (right). Each further compensator is its kind's default design on "
        "the nominal stage (DOB and ESO matched to the Kalman observer's bandwidth); the "
        "verdicts against the paper use the paper's controllers only."
    ),
}


def controllers_shown(rep: StudyView) -> list[str]:
    """The paper's PID and constant-R observer, then the study's further compensators.

    Parameters
    ----------
    rep : StudyView
        The study.

    Returns
    -------
    list of str
        Controller labels in the order drawn.
    """
    return [Controller.PID, Controller.PID_KF, *getattr(rep, "compensators", ())]


def save_compensator_figure(rep: StudyView, path: Path) -> Path:
    """Draw the compensators figure (see :data:`COMPENSATOR_CAPTIONS`).

    Parameters
    ----------
    rep : StudyView
        The study, with further compensators.
    path : pathlib.Path
        Destination PNG.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    grid = [(f, a) for f in data.SINE_FREQUENCIES_HZ for a in data.SINE_AMPLITUDES_M]
    sine = {(r["controller"], r["frequency_hz"], r["amplitude_nm"]): r for r in rep.sine_rows()}
    linear = {r["controller"]: r["nrmse_percent"] for r in rep.linear_rows()}
    shown = controllers_shown(rep)
    fig, axes = new_figure((13, 4.4), 1, 3)
    ax_s, ax_l, ax_e = axes[0]
    x = np.arange(len(grid))
    for i, c in enumerate(shown):
        y = [sine[(c, f, a * 1e9)]["nrmse_percent"] for f, a in grid]
        ax_s.semilogy(x, y, "o-", ms=3, color=f"C{i}", label=str(c))
    ax_s.set_xticks(x, [f"{f:g}/{a * 1e9:g}" for f, a in grid], rotation=60, fontsize=7)
    ax_s.set_xlabel("sine: frequency (Hz) / amplitude (nm)")
    ax_s.set_ylabel("NRMSE (%)")
    ax_s.grid(alpha=0.3, which="both")
    ax_s.legend(fontsize=7)
    lin = [*shown[:2], Controller.PID_KF_ADAPTIVE, *shown[2:]]
    ax_l.bar(
        np.arange(len(lin)),
        [linear[c] for c in lin],
        color=[f"C{shown.index(c)}" if c in shown else "C9" for c in lin],
    )
    ax_l.set_yscale("log")
    ax_l.set_xticks(np.arange(len(lin)), [str(c) for c in lin], rotation=60, fontsize=7)
    ax_l.set_ylabel("NRMSE of the linear move (%)")
    ax_l.grid(alpha=0.3, axis="y", which="both")
    for i, c in enumerate(shown[1:], start=1):
        o = next(
            o
            for o in rep.outcomes
            if o.result is not None and o.spec.kind == "sine" and o.spec.controller == c
        )
        res, start = o.result, metric_start(o.spec)
        w = res.t >= start
        ax_e.plot(res.t[w], res.error[w] * 1e9, lw=0.8, color=f"C{i}", label=str(c))
    ax_e.set_xlabel("time (s)")
    ax_e.set_ylabel("tracking error (nm), 0.5 Hz / 2000 nm sine")
    ax_e.grid(alpha=0.3)
    ax_e.legend(fontsize=7)
    return save_png(fig, path)
