"""The figures of the paper study: one PNG per figure of the founding paper.

Every function here draws run outcomes and rows a
:class:`~nanostage.studies.paper.study.Reproduction` already holds; none simulates. The
only thing rebuilt is the linear move's reference
(:func:`~nanostage.studies.paper.runs.linear_move`), a trajectory, not physics, for its
velocity and acceleration. Axes are in nm, nm/s, nm/s^2 and s as in the paper; forces in
N. Each figure function gets only the runs it draws, so the figures can be rendered by
:func:`~nanostage.parallel.parallel_map` in other processes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ...parallel import parallel_map, submit_map
from ...report.plotting import new_figure, save_png
from ...sim.plot import draw_tracking, envelope
from ...trajectory import Trajectory
from ..controllers import Controller
from .runs import RunOutcome, StudyView, linear_move, metric_start

if TYPE_CHECKING:  # pragma: no cover
    from ...sim import SimulationResult

NM = 1e9  # m -> nm
MM = 1e3  # m -> mm
MN = 1e3  # N -> mN

#: figure name -> caption (the HTML report shows these under the images)
CAPTIONS: dict[str, str] = {
    "fig03_trajectory": (
        "Counterpart of Fig. 3: the jerk-limited linear move, 10 mm (10,000,000 nm) out and back "
        "with rests: reference position, velocity and acceleration."
    ),
    "fig04_sine_pid": (
        "Counterpart of Fig. 4: PID alone on the 0.5 Hz / 2000 nm sine. Top: reference and "
        "measured position; bottom: tracking error. The shaded start-up period is not "
        "evaluated."
    ),
    "fig05_sine_kf": (
        "Counterpart of Fig. 5: PID with the friction observer (constant R) on the same sine, "
        "error axis as in Fig. 4."
    ),
    "fig06_nrmse_pid": (
        "Counterpart of Fig. 6: NRMSE of the PID alone over the sine amplitude; the star is "
        "the paper's value at 0.5 Hz / 2000 nm."
    ),
    "fig07_nrmse_kf": (
        "Counterpart of Fig. 7: NRMSE of the PID with the observer (constant R) over the "
        "sine amplitude; the star is the paper's value at 0.5 Hz / 2000 nm."
    ),
    "fig08_linear_pid": (
        "Counterpart of Fig. 8: tracking error of the linear move, PID alone; the reference "
        "velocity above shows the phases of the move."
    ),
    "fig09_linear_kf": (
        "Counterpart of Fig. 9: the linear move with the observer and a constant R "
        "(error axis as in Figs. 8 and 10)."
    ),
    "fig10_linear_kf_adaptive": (
        "Counterpart of Fig. 10: the linear move with the observer and R scaled with the velocity."
    ),
    "friction_sine": (
        "nanostage's own figure (the paper has none like it): true friction force and the "
        "observer's estimate on the 0.5 Hz / 2000 nm sine, and their difference."
    ),
    "friction_linear": (
        "nanostage's own figure (the paper has none like it): true friction force and the "
        "observer's estimate on the linear move, constant R (left) and velocity-scaled R "
        "(right), and their difference."
    ),
}

FIGURE_NAMES = tuple(CAPTIONS)


#: the amplitude (nm) of the paper's headline sine (Figs. 4-7)
HEAD_AMPLITUDE_NM = 2000.0

_LABELS = {
    Controller.PID: "PID alone",
    Controller.PID_KF: "PID + observer (constant R)",
    Controller.PID_KF_ADAPTIVE: "PID + observer (adaptive R)",
}


def _kept(rep: StudyView, kind: str, controller: str) -> RunOutcome:
    """The outcome whose signals were kept for a figure."""
    for o in rep.outcomes:
        if o.result is not None and o.spec.kind == kind and o.spec.controller == controller:
            return o
    raise KeyError(f"the reproduction kept no {kind} run with {controller!r}")


def _case(o: RunOutcome) -> str:
    s = o.spec
    label = _LABELS.get(s.controller, s.controller)
    if s.kind == "sine":
        return f"{label}, sine {s.frequency_hz:g} Hz / {s.amplitude_m * NM:g} nm"
    return f"{label}, linear move"


def _nrmse_text(value: float) -> str:
    return f"NRMSE {value:.3g} %"


def _linear_reference(traj: Trajectory, result: SimulationResult):
    """The reference velocity of the move on the run's time grid (m/s)."""
    if traj.t.size == result.t.size:
        return traj.velocity
    # a run on another grid: its own reference, differenced (a trajectory, not physics)
    return np.gradient(result.reference, result.t)


def _error_limit(results: list[tuple[SimulationResult, float]]) -> float:
    """Symmetric error-axis limit (nm) covering every run's metric window, plus 10 %."""
    peak = 0.0
    for res, start in results:
        w = res.t >= start
        if np.any(w):
            e = np.abs(res.error[w])
            e = e[np.isfinite(e)]
            if e.size:
                peak = max(peak, float(e.max()))
    return 1.1 * peak * NM if peak > 0 else 1.0


def _mark_window(ax, start: float) -> None:
    """Shade the start-up part of a run that the metrics leave out."""
    if start > 0:
        ax.axvspan(0.0, start, color="0.85", zorder=0, lw=0)
        ax.axvline(start, color="0.4", lw=0.8, ls=":")


def fig_trajectory(traj: Trajectory, path: Path) -> Path:
    """Position, velocity and acceleration of the paper's linear move (Fig. 3).

    Parameters
    ----------
    traj : Trajectory
        The move, :func:`~nanostage.studies.paper.runs.linear_move`.
    path : pathlib.Path
        Destination PNG.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig, axes = new_figure((8, 6.5), 3, 1, sharex=True)
    ax_x, ax_v, ax_a = axes[:, 0]
    # a 10 mm move reads in mm, mm/s and mm/s^2 (in nm it needs a 1e7 axis multiplier)
    ax_x.plot(*envelope(traj.t, traj.position * MM), lw=1.2)
    ax_x.set_ylabel("position (mm)")
    ax_v.plot(*envelope(traj.t, traj.velocity * MM), lw=1.2, color="C1")
    ax_v.set_ylabel("velocity (mm/s)")
    ax_a.plot(*envelope(traj.t, traj.acceleration * MM), lw=1.2, color="C2")
    ax_a.set_ylabel("acceleration (mm/s$^2$)")
    ax_a.set_xlabel("time (s)")
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
    ax_x.set_title(
        f"Fig. 3 - linear move: {traj.position.max() * MM:g} mm and back, "
        f"{traj.velocity.max() * MM:g} mm/s cruise",
        fontsize=10,
    )
    return save_png(fig, path)


def fig_sine(o: RunOutcome, number: int, ylim: float, path: Path) -> Path:
    """Reference vs position and the error of the 0.5 Hz / 2000 nm sine (Figs. 4 and 5).

    Parameters
    ----------
    o : RunOutcome
        The kept sine run (PID alone or with the observer).
    number : int
        The paper's figure number (for the title).
    ylim : float
        Error axis limit (nm), shared by Figs. 4 and 5 so the reduction shows.
    path : pathlib.Path
        Destination PNG.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    res = o.result
    start = metric_start(o.spec)
    fig, axes = new_figure((8, 5.5), 2, 1, sharex=True)
    ax_x, ax_e = axes[:, 0]
    signals = {
        name: envelope(res.t, getattr(res, name))
        for name in ("reference", "measured_position", "error")
    }
    draw_tracking(signals, axes=(ax_x, ax_e), metric_start=start)
    # shared with the other sine figure, so the observer's reduction shows
    ax_e.set_ylim(-ylim, ylim)
    ax_x.set_title(f"Fig. {number} - {_case(o)}: {_nrmse_text(o.nrmse_percent)}")
    return save_png(fig, path)


def fig_nrmse(
    sine_rows: Sequence[dict[str, Any]],
    controller: str,
    number: int,
    path: Path,
    paper_value: float | None = None,
) -> Path:
    """NRMSE over the amplitude, one curve per frequency (Figs. 6 and 7).

    Parameters
    ----------
    sine_rows : sequence of dict
        The study's :meth:`~nanostage.studies.paper.study.Reproduction.sine_rows`.
    controller : Controller or str
        :attr:`Controller.PID` or :attr:`Controller.PID_KF`.
    number : int
        The paper's figure number (for the title).
    path : pathlib.Path
        Destination PNG.
    paper_value : float, optional
        The paper's NRMSE (%) at 0.5 Hz / 2000 nm, drawn as a star beside ours.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from matplotlib.ticker import FixedLocator, NullFormatter, StrMethodFormatter

    rows = [r for r in sine_rows if r["controller"] == controller]
    freqs = sorted({r["frequency_hz"] for r in rows})
    amps = sorted({float(r["amplitude_nm"]) for r in rows})
    fig, axes = new_figure((7, 4.8), 1, 1)
    ax = axes[0, 0]
    for i, f in enumerate(freqs):
        pts = sorted(
            (r["amplitude_nm"], r["nrmse_percent"]) for r in rows if r["frequency_hz"] == f
        )
        a, n = np.array(pts).T
        ax.plot(a, n, "o-", color=f"C{i}", label=f"{f:g} Hz")
    if paper_value is not None:
        ax.plot(
            [HEAD_AMPLITUDE_NM],
            [paper_value],
            "*",
            ms=14,
            color="k",
            label=f"paper, 0.5 Hz / 2000 nm: {paper_value:g} %",
        )
        ax.annotate(
            f"paper {paper_value:g} %",
            (HEAD_AMPLITUDE_NM, paper_value),
            xytext=(8, -4),
            textcoords="offset points",
            fontsize=8,
        )
    ax.set_xscale("log")
    # the grid's own amplitudes as ticks, written out: 1000, 2000, 5000, 10000
    ax.xaxis.set_major_locator(FixedLocator(amps))
    ax.xaxis.set_major_formatter(StrMethodFormatter("{x:.0f}"))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("amplitude (nm)")
    ax.set_ylabel("NRMSE (%)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3, which="both")
    ax.legend(title="frequency", fontsize=8)
    label = _LABELS.get(controller, controller)
    head = [
        r["nrmse_percent"]
        for r in rows
        if np.isclose(r["frequency_hz"], 0.5) and np.isclose(r["amplitude_nm"], HEAD_AMPLITUDE_NM)
    ]
    suffix = f"\n0.5 Hz / 2000 nm: {_nrmse_text(head[0])}" if head else ""
    if head and paper_value is not None:
        suffix += f" (paper {paper_value:g} %)"
    ax.set_title(f"Fig. {number} - {label}: NRMSE over amplitude{suffix}", fontsize=10)
    return save_png(fig, path)


def fig_linear(o: RunOutcome, number: int, ylim: float, velocity, path: Path) -> Path:
    """Tracking error of the linear move over time, reference velocity above (Figs. 8-10).

    Parameters
    ----------
    o : RunOutcome
        The kept linear-move run of one controller.
    number : int
        The paper's figure number (for the title).
    ylim : float
        Error axis limit (nm), shared by Figs. 8 to 10.
    velocity : numpy.ndarray
        Reference velocity on the run's grid (m/s).
    path : pathlib.Path
        Destination PNG.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    res = o.result
    fig, axes = new_figure((8, 5.5), 2, 1, sharex=True, gridspec_kw={"height_ratios": [1, 2.5]})
    ax_v, ax_e = axes[:, 0]
    ax_v.plot(*envelope(res.t, velocity * NM), color="C1", lw=1)
    ax_v.set_ylabel("ref. velocity\n(nm/s)")
    ax_v.grid(alpha=0.3)
    ax_e.plot(*envelope(res.t, res.error * NM), color="C3", lw=0.6)
    ax_e.set_ylim(-ylim, ylim)
    ax_e.set_xlim(res.t[0], res.t[-1])
    ax_e.set_ylabel("error (nm)")
    ax_e.set_xlabel("time (s)")
    ax_e.grid(alpha=0.3)
    ax_v.set_title(
        f"Fig. {number} - {_case(o)}\n{_nrmse_text(o.nrmse_percent)}, "
        f"RMS error {o.rms_error_nm:.3g} nm, peak {o.peak_error_nm:.3g} nm",
        fontsize=10,
    )
    return save_png(fig, path)


def _friction_panels(ax_f, ax_d, res: SimulationResult) -> None:
    ax_f.plot(*envelope(res.t, res.friction), color="k", lw=1.0, label="true friction")
    ax_f.plot(
        *envelope(res.t, res.friction_estimate), color="C0", lw=0.8, ls="--", label="estimate"
    )
    ax_f.set_ylabel("force (N)")
    ax_f.legend(loc="upper right", fontsize=8)
    ax_f.grid(alpha=0.3)
    ax_d.plot(*envelope(res.t, (res.friction - res.friction_estimate) * MN), color="C3", lw=0.6)
    ax_d.set_ylabel("true - estimate (mN)")
    ax_d.set_xlabel("time (s)")
    ax_d.grid(alpha=0.3)
    ax_d.set_xlim(res.t[0], res.t[-1])


def fig_friction_sine(o: RunOutcome, path: Path) -> Path:
    """True and estimated friction on the 0.5 Hz / 2000 nm sine, and the difference.

    Parameters
    ----------
    o : RunOutcome
        The kept sine run with the observer (constant R).
    path : pathlib.Path
        Destination PNG.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig, axes = new_figure((8, 5.5), 2, 1, sharex=True)
    _friction_panels(axes[0, 0], axes[1, 0], o.result)
    for ax in axes[:, 0]:
        _mark_window(ax, metric_start(o.spec))
    axes[0, 0].set_title(f"friction, {_case(o)}: {_nrmse_text(o.nrmse_percent)}", fontsize=10)
    return save_png(fig, path)


def fig_friction_linear(outcomes: Sequence[RunOutcome], path: Path) -> Path:
    """True and estimated friction on the linear move, constant and adaptive R.

    Parameters
    ----------
    outcomes : sequence of RunOutcome
        The kept linear-move runs with constant R and with adaptive R, in that order.
    path : pathlib.Path
        Destination PNG.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig, axes = new_figure((12, 6.0), 2, 2, sharex=True, sharey="row")
    # room for the suptitle above the panel titles
    fig.subplots_adjust(top=1.0 - 0.8 / 6.0)
    for col, o in enumerate(outcomes):
        _friction_panels(axes[0, col], axes[1, col], o.result)
        axes[0, col].set_title(
            f"{_LABELS.get(o.spec.controller, o.spec.controller)}: {_nrmse_text(o.nrmse_percent)}",
            fontsize=10,
        )
    axes[0, 1].set_ylabel("")
    axes[1, 1].set_ylabel("")
    fig.suptitle("Friction force and its estimate on the linear move", y=0.995)
    return save_png(fig, path)


def _paper_value(key: str) -> float | None:
    """The paper's reported number under ``key`` in PAPER_RESULTS (None if absent)."""
    from .data import PAPER_RESULTS

    for result in PAPER_RESULTS:
        if result.key == key:
            return result.value
    return None


def _draw(job: tuple[Callable[..., Path], tuple]) -> Path:
    func, args = job
    return func(*args)


def save_paper_figures(
    rep: StudyView, out_dir: Path, workers: int | None = None, executor: Executor | None = None
) -> dict[str, Path]:
    """Write the counterparts of the paper's Figs. 3 to 10 and two friction figures as PNGs.

    Draws only what ``rep`` holds (its metrics and the kept runs: the 0.5 Hz / 2000 nm
    sine with and without the observer, the linear move with each controller); nothing
    is simulated. Figs. 4 and 5 share their error axis, as do Figs. 8 to 10, so the
    reduction by the observer is visible at a glance.

    Parameters
    ----------
    rep : StudyView
        The study, from :func:`~nanostage.studies.paper.schedule.run_paper`.
    out_dir : pathlib.Path
        Folder to write into (created if missing).
    workers : int, optional
        Processes drawing the figures (:func:`~nanostage.parallel.parallel_map`; each
        gets only the runs of its figure); the CPU count if omitted, 1 to draw here.
    executor : concurrent.futures.Executor, optional
        Draw there instead (``workers`` is then ignored).

    Returns
    -------
    dict of str to pathlib.Path
        Figure name (a key of :data:`CAPTIONS`, e.g. ``"fig04_sine_pid"``) to the PNG
        written, in the paper's order.

    Examples
    --------
    >>> from nanostage.studies.paper import run_paper  # doctest: +SKIP
    >>> paths = save_paper_figures(run_paper(), Path("out"))  # doctest: +SKIP
    >>> sorted(paths)[0]  # doctest: +SKIP
    'fig03_trajectory'
    """
    if executor is not None:
        paths, wait = start_paper_figures(rep, out_dir, executor)
        wait()
        return paths
    jobs = _figure_jobs(rep, Path(out_dir))
    paths = parallel_map(_draw, jobs.values(), workers=workers)
    return dict(zip(jobs, paths, strict=True))


def start_paper_figures(
    rep: StudyView, out_dir: Path, executor: Executor
) -> tuple[dict[str, Path], Callable[[], None]]:
    """:func:`save_paper_figures` in two halves: hand the figures to ``executor`` now
    (this returns at once), wait for them with the returned ``wait()``.

    Parameters
    ----------
    rep : StudyView
        The study.
    out_dir : pathlib.Path
        Folder to write into (created if missing).
    executor : concurrent.futures.Executor
        Where the figures are drawn, longest first; it must write into this machine's
        ``out_dir`` (a local process pool).

    Returns
    -------
    paths : dict of str to pathlib.Path
        What :func:`save_paper_figures` returns, the files written once ``wait()``
        has returned.
    wait : callable
        Waits for the figures (raises a drawing's error).
    """
    out = Path(out_dir)
    jobs = _figure_jobs(rep, out)
    # the figures of whole runs (the linear move's 360,000 samples) take longest
    names = sorted(jobs, key=lambda name: name not in _LONG)
    pending = submit_map(_draw, [jobs[name] for name in names], executor)
    paths = {name: out / f"{name}.png" for name in jobs}

    def wait() -> None:
        for name, path in zip(names, pending.results(), strict=True):
            if Path(path) != paths[name]:  # pragma: no cover - each figure writes its own
                raise RuntimeError(f"figure {name} was written to {path}, not {paths[name]}")

    return paths, wait


#: the figures that take longest to draw (:func:`start_paper_figures` submits them first)
_LONG = frozenset({"friction_linear", "fig03_trajectory"})


def _figure_jobs(rep: StudyView, out: Path) -> dict[str, tuple[Callable[..., Path], tuple]]:
    """Figure name to ``(function, arguments)`` drawing it into ``out``, paper's order."""
    out.mkdir(parents=True, exist_ok=True)

    def dest(name: str) -> Path:
        return out / f"{name}.png"

    traj = linear_move(rep.stage.control_rate)
    sines = {c: _kept(rep, "sine", c) for c in (Controller.PID, Controller.PID_KF)}
    sine_lim = _error_limit([(o.result, metric_start(o.spec)) for o in sines.values()])
    linear = {c: _kept(rep, "linear", c) for c in Controller}
    lin_lim = _error_limit([(o.result, metric_start(o.spec)) for o in linear.values()])
    rows = rep.sine_rows()
    jobs: dict[str, tuple[Callable[..., Path], tuple]] = {
        "fig03_trajectory": (fig_trajectory, (traj, dest("fig03_trajectory"))),
        "fig04_sine_pid": (fig_sine, (sines[Controller.PID], 4, sine_lim, dest("fig04_sine_pid"))),
        "fig05_sine_kf": (
            fig_sine,
            (sines[Controller.PID_KF], 5, sine_lim, dest("fig05_sine_kf")),
        ),
        "fig06_nrmse_pid": (
            fig_nrmse,
            (rows, Controller.PID, 6, dest("fig06_nrmse_pid"), _paper_value("sine_pid")),
        ),
        "fig07_nrmse_kf": (
            fig_nrmse,
            (rows, Controller.PID_KF, 7, dest("fig07_nrmse_kf"), _paper_value("sine_kf")),
        ),
    }
    for number, (name, controller) in enumerate(
        (
            ("fig08_linear_pid", Controller.PID),
            ("fig09_linear_kf", Controller.PID_KF),
            ("fig10_linear_kf_adaptive", Controller.PID_KF_ADAPTIVE),
        ),
        start=8,
    ):
        o = linear[controller]
        velocity = _linear_reference(traj, o.result)
        jobs[name] = (fig_linear, (o, number, lin_lim, velocity, dest(name)))
    jobs["friction_sine"] = (
        fig_friction_sine,
        (sines[Controller.PID_KF], dest("friction_sine")),
    )
    jobs["friction_linear"] = (
        fig_friction_linear,
        (
            (linear[Controller.PID_KF], linear[Controller.PID_KF_ADAPTIVE]),
            dest("friction_linear"),
        ),
    )
    return jobs
