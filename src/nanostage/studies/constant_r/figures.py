"""Figure and report section of the constant-R study (plotting only; nothing simulated)."""

from __future__ import annotations

import html
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ...parallel import submit_map
from ...report.html import Figure, Section, number, table
from ...sim import SimulationResult
from ...sim.plot import envelope
from .._study import CONSTANT_R_ANCHOR
from ..controllers import Controller
from .conditions import Condition
from .cruise import CRUISE_FRACTION, CruiseOutcome


class CruiseStudyView(Protocol):
    """What the figure and the section read from the study (a
    :class:`~nanostage.studies.constant_r.study.ConstantRResult`)."""

    conditions: tuple[Condition, ...]
    telling: str
    kept: dict[str, SimulationResult]
    kept_cruise: np.ndarray
    seed: int
    distance: float

    def outcome(self, label: str, controller: str) -> CruiseOutcome:
        """The outcome of one condition and controller."""
        ...

    def rows(self) -> list[dict[str, Any]]:
        """One row per run."""
        ...


#: name of the figure written by :func:`constant_r_section`
FIGURE_NAME = "constant_r_study"
CAPTION = (
    "Constant R at speed: (a) true tracking error in the cruise phase of the shortened "
    "linear move under the most telling condition, constant vs velocity-scaled R; (b) "
    "cruise-phase RMS of the measured error per condition and controller."
)
TITLE = "Constant R at speed"


def study_html(study: CruiseStudyView) -> str:
    """The study's rows as a self-contained, escaped HTML fragment.

    Parameters
    ----------
    study : CruiseStudyView
        The finished study.

    Returns
    -------
    str
        A paragraph and a ``<table>``.
    """
    e = html.escape
    cols = [
        ("condition", "condition"),
        ("controller", "controller"),
        ("bandwidth_hz", "PID crossover (Hz)"),
        ("cruise_rms_nm", "cruise rms (nm)"),
        ("cruise_pp_nm", "cruise p-p, true (nm)"),
        ("frequency_hz", "cruise error frequency (Hz)"),
        ("min_velocity_ratio", "v_min / v_max"),
        ("nrmse_percent", "NRMSE (%)"),
        ("stable", "stable"),
        ("limit_cycle", "limit cycle"),
        ("reason", "note"),
    ]
    rows = study.rows()
    # a column that is empty in every row (no run skipped or unstable) is left out
    cols = [(k, t) for k, t in cols if k != "reason" or any(r.get(k) for r in rows)]
    body = [
        [
            (e(number(row[k])), "num" if isinstance(row[k], float) else "")
            if row[k] is not None
            else ("n/a", "")
            for k, _ in cols
        ]
        for row in rows
    ]
    intro = (
        f"Shortened linear move ({study.distance * 1e3:g} mm at 0.4 mm/s, seed "
        f"{study.seed}); cruise phase |v_ref| &gt; {CRUISE_FRACTION:g} v_max. Conditions: "
        + "; ".join(f"<b>{e(c.label)}</b>: {e(c.justification)}" for c in study.conditions)
        + ". See docs/calibration.md.</p>\n<p>Columns: <i>cruise rms</i> is the RMS of the "
        "measured error in the cruise phase; <i>cruise p-p, true</i> the peak-to-peak true "
        "error (reference &minus; position) there; <i>cruise error frequency</i> the "
        "dominant frequency of that error (its FFT peak: the oscillation's frequency where "
        "there is one); <i>v_min / v_max</i> the smallest true slider velocity in the cruise "
        "over the cruise speed (0 or below: the slider stopped or reversed, stick-slip)."
    )
    return f"<p>{intro}</p>\n" + table("constant-r-table", [t for _, t in cols], body)


def plot_constant_r(study: CruiseStudyView, path: str | Path | None = None):
    """(a) Cruise-phase error of the telling condition; (b) cruise RMS per condition.

    Parameters
    ----------
    study : CruiseStudyView
        The computed study.
    path : str or pathlib.Path, optional
        Save the figure there (PNG at 120 dpi).

    Returns
    -------
    matplotlib.figure.Figure
        Two panels.
    """
    import matplotlib.pyplot as plt

    names = {
        Controller.PID: "PID",
        Controller.PID_KF: "constant R",
        Controller.PID_KF_ADAPTIVE: "adaptive R",
    }
    fig, (ax_e, ax_b) = plt.subplots(1, 2, figsize=(13, 4.8))
    # fixed margins (room for the rotated condition labels) instead of a layout engine
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.27, top=0.93, wspace=0.17)
    mask = study.kept_cruise
    if not study.kept:
        ax_e.text(
            0.5,
            0.5,
            "no condition could be run on this stage",
            ha="center",
            transform=ax_e.transAxes,
        )
    for controller, color in ((Controller.PID_KF, "C3"), (Controller.PID_KF_ADAPTIVE, "C0")):
        if controller not in study.kept:
            continue
        res = study.kept[controller]
        err = (res.reference - res.position)[mask[: res.t.size]] * 1e9
        o = study.outcome(study.telling, controller)
        ax_e.plot(
            *envelope(res.t[mask[: res.t.size]], err),
            lw=0.6,
            color=color,
            label=f"{names[controller]}: {o.cruise_ac_rms_nm:.3g} nm rms",
        )
    ax_e.set_xlabel("time (s)")
    ax_e.set_ylabel("true error in the cruise (nm)")
    ax_e.set_title(f"(a) {study.telling}")
    ax_e.grid(alpha=0.3)
    ax_e.legend(fontsize=8, loc="upper right")
    labels = [c.label for c in study.conditions]
    x = np.arange(len(labels))
    for j, controller in enumerate(Controller):
        rms = [study.outcome(lab, controller).cruise_rms_nm for lab in labels]
        ax_b.bar(x + (j - 1) * 0.27, rms, 0.27, label=names[controller], color=f"C{(2, 3, 0)[j]}")
    ax_b.set_yscale("log")
    ax_b.set_xticks(x, labels, rotation=30, ha="right", fontsize=8)
    ax_b.set_ylabel("cruise rms of the measured error (nm)")
    ax_b.set_title("(b) per condition")
    ax_b.grid(alpha=0.3, axis="y", which="both")
    ax_b.legend(fontsize=8)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def constant_r_section(study: CruiseStudyView, out: Path) -> Section:
    """Write ``constant_r_study.png`` into ``out``; the table and the figure as a section.

    Parameters
    ----------
    study : CruiseStudyView
        The computed study.
    out : pathlib.Path
        Folder (created if missing).

    Returns
    -------
    Section
        Titled "Constant R at speed".
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _draw((study, out / f"{FIGURE_NAME}.png"))
    return _section(study, out)


def start_constant_r_section(
    study: CruiseStudyView, out: Path, executor: Executor
) -> Callable[[], Section]:
    """:func:`constant_r_section` with the figure drawn on ``executor`` (a local process
    pool): this returns at once, ``finish()`` waits for the figure.

    Parameters
    ----------
    study : CruiseStudyView
        The computed study (pickled to the pool).
    out : pathlib.Path
        Folder (created if missing).
    executor : concurrent.futures.Executor
        Where the figure is drawn.

    Returns
    -------
    callable
        ``finish() -> Section``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pending = submit_map(_draw, [(study, out / f"{FIGURE_NAME}.png")], executor)
    section = _section(study, out)

    def finish() -> Section:
        pending.results()
        return section

    return finish


def _draw(job: tuple[CruiseStudyView, Path]) -> Path:
    import matplotlib.pyplot as plt

    study, path = job
    plt.close(plot_constant_r(study, path))
    return path


def _section(study: CruiseStudyView, out: Path) -> Section:
    path = out / f"{FIGURE_NAME}.png"
    return Section(
        TITLE, study_html(study), (Figure(FIGURE_NAME, path, CAPTION),), anchor=CONSTANT_R_ANCHOR
    )
