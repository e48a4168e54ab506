"""The paper study's figure of the compensators run beside the paper's controllers
(``nanostage reproduce --compensators``): drawn from what the study holds, nothing
simulated."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...report.plotting import new_figure, save_png
from ..controllers import Controller
from . import data
from .runs import StudyView

#: figure name -> caption, for the report
COMPENSATOR_CAPTIONS = {
    "compensators": (
        "The compensators beside the paper's controllers, each with the same PID: NRMSE on "
        "every sine of the paper's grid (left; frequency / amplitude) and NRMSE of the "
        "linear move (right). Each further compensator is its kind's default design on "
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
    from matplotlib.ticker import NullFormatter

    grid = [(f, a) for f in data.SINE_FREQUENCIES_HZ for a in data.SINE_AMPLITUDES_M]
    sine = {(r["controller"], r["frequency_hz"], r["amplitude_nm"]): r for r in rep.sine_rows()}
    linear = {r["controller"]: r["nrmse_percent"] for r in rep.linear_rows()}
    shown = controllers_shown(rep)
    fig, axes = new_figure((12, 5), 1, 2, gridspec_kw={"width_ratios": (3, 2)})
    # room for the rotated grid labels and the bar labels
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.2, top=0.9, wspace=0.45)
    ax_s, ax_l = axes[0]
    x = np.arange(len(grid))
    for i, c in enumerate(shown):
        y = [sine[(c, f, a * 1e9)]["nrmse_percent"] for f, a in grid]
        ax_s.semilogy(x, y, "o-", ms=3, color=f"C{i}", label=str(c))
    ax_s.set_xticks(x, [f"{f:g} / {a * 1e9:g}" for f, a in grid], rotation=60, fontsize=7)
    ax_s.set_xlabel("sine: frequency (Hz) / amplitude (nm)")
    ax_s.set_ylabel("NRMSE (%)")
    ax_s.set_title("the paper's 12 sines", fontsize=10)
    ax_s.grid(alpha=0.3, which="both")
    ax_s.legend(fontsize=7, ncol=2)
    lin = [*shown[:2], Controller.PID_KF_ADAPTIVE, *shown[2:]]
    colours = {c: f"C{i}" for i, c in enumerate(shown)} | {Controller.PID_KF_ADAPTIVE: "C9"}
    y = np.arange(len(lin))[::-1]
    ax_l.barh(y, [linear[c] for c in lin], color=[colours[c] for c in lin])
    ax_l.set_xscale("log")
    ax_l.xaxis.set_minor_formatter(NullFormatter())
    ax_l.set_yticks(y, [str(c) for c in lin], fontsize=8)
    ax_l.set_xlabel("NRMSE (%)")
    ax_l.set_title(f"the {data.LINEAR_DISTANCE_M * 1e3:g} mm linear move", fontsize=10)
    ax_l.grid(alpha=0.3, axis="x", which="both")
    return save_png(fig, path)
