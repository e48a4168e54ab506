"""Margins, peaks and sensitivities of the study's controllers (nanostage.analysis), as a
section of the report: the PID alone, with the constant-R observer and with the
velocity-scaled one frozen at the paper's 0.4 mm/s."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ...analysis import Analysis, LoopAnalysis, analyze, analyze_loop, loop_label
from ...analysis.figures import save_figures, start_figures
from ...analysis.result import METRICS
from ...compensators import ObserverConfig
from ...io import atomic_write_text
from ...report.html import Figure, Section, escape, table
from ...stage import Stage
from .._study import Setup
from ..controllers import DEFAULT_BANDWIDTH_HZ, Controller, build_controller
from ..paper import data as paper

#: the speed at which the velocity-scaled R is frozen: the paper's linear move (m/s)
CRUISE_SPEED = paper.LINEAR_MAX_VELOCITY


@dataclass(frozen=True, eq=False)
class LoopAnalysisResult:
    """The analysed loops of the study's controllers.

    Parameters
    ----------
    analysis : Analysis
        ``pid`` and ``pid+kf`` (:func:`nanostage.analysis.analyze`).
    adaptive : LoopAnalysis
        ``pid+kf-adaptive`` at :data:`CRUISE_SPEED`.
    bandwidth_hz : float
        The PID crossover asked for (Hz).
    wall_time_s : float
        Wall time of the analysis (s).
    """

    analysis: Analysis
    adaptive: LoopAnalysis
    bandwidth_hz: float
    wall_time_s: float

    @property
    def loops(self) -> tuple[LoopAnalysis, ...]:
        """Every loop, ``pid`` first."""
        return (*self.analysis.loops, self.adaptive)

    def summary(self) -> dict[str, Any]:
        """``loop_analysis``: per loop its metrics (``summary.json``).

        Returns
        -------
        dict
            JSON-ready.
        """
        return {"loop_analysis": {loop.label: loop.metrics() for loop in self.loops}}

    def save(self, out: Path) -> Section:
        """Write ``analysis.json`` and the ``analysis_*.png`` figures; the report section.

        Parameters
        ----------
        out : pathlib.Path
            The output folder.

        Returns
        -------
        Section
            A table of the margins and the four figures.
        """
        return self.start_save(out)()

    def start_save(self, out: Path, executor: Executor | None = None) -> Callable[[], Section]:
        """:meth:`save` with the figures drawn on ``executor`` (a local process pool);
        without one they are drawn here, before this returns.

        Parameters
        ----------
        out : pathlib.Path
            The output folder.
        executor : concurrent.futures.Executor, optional
            Where the figures are drawn.

        Returns
        -------
        callable
            ``finish() -> Section``: waits for the figures.
        """
        out = Path(out)
        record = {**self.analysis.to_dict(), "bandwidth_hz": self.bandwidth_hz}
        record["loops"][self.adaptive.label] = self.adaptive.metrics()
        atomic_write_text(out / "analysis.json", json.dumps(record, indent=2) + "\n")
        if executor is None:
            figures = save_figures(self.loops, out)

            def wait() -> None:
                return None

        else:
            figures, wait = start_figures(self.loops, out, executor)
        section = self._section(figures)

        def finish() -> Section:
            wait()
            return section

        return finish

    def _section(self, figures: list[tuple[str, Path, str]]) -> Section:
        keys = ("stable", *METRICS, "observer_bandwidth_hz")
        rows = []
        for loop in self.loops:
            metrics = loop.metrics()
            cells = [(escape(loop.label), "")]
            for key in keys:
                value = metrics[key]
                text = {True: "yes", False: "NO"}.get(value) if isinstance(value, bool) else None
                if text is None:
                    text = "-" if value is None else f"{value:.3g}"
                cells.append((escape(text), "num"))
            rows.append(cells)
        header = (
            "loop",
            "stable",
            "crossover (Hz)",
            "gain margin (dB)",
            "phase margin (deg)",
            "disk margin",
            "peak |S|",
            "peak |T|",
            "observer bandwidth (Hz)",
        )
        intro = (
            "<p>The sampled loop of the nominal stage (ZOH at the control period, the "
            "measurement and command delays, friction left out) with each controller, "
            "analysed on python-control (docs/analysis.md): margins of the loop gain L "
            "broken at the plant input, peaks of S and T up to Nyquist. The velocity-scaled "
            f"R is frozen at {1e3 * CRUISE_SPEED:g} mm/s.</p>"
        )
        body = intro + table("loop-analysis", header, rows)
        return Section(
            "Loop analysis",
            body,
            tuple(Figure(f"analysis-{stem}", path, caption) for stem, path, caption in figures),
        )


def run_loop_analysis(
    stage: Stage,
    *,
    bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ,
    config: ObserverConfig | None = None,
    adaptive: ObserverConfig | None = None,
) -> LoopAnalysisResult:
    """Analyse the study's controllers on the nominal ``stage``.

    Parameters
    ----------
    stage : Stage
        The nominal stage (the controllers are designed on it and analysed on it).
    bandwidth_hz : float
        PID crossover (Hz).
    config, adaptive : ObserverConfig, optional
        Observer tunings with constant and velocity-scaled R; the paper's if omitted.

    Returns
    -------
    LoopAnalysisResult
        The loops.
    """
    t0 = time.perf_counter()
    pid, kf = build_controller(Controller.PID_KF, stage, bandwidth_hz, config=config)
    _, kf_adaptive = build_controller(
        Controller.PID_KF_ADAPTIVE, stage, bandwidth_hz, adaptive=adaptive
    )
    result = analyze(stage, pid, kf)
    frozen = analyze_loop(
        stage, pid, kf_adaptive, label=loop_label(kf_adaptive, CRUISE_SPEED), speed=CRUISE_SPEED
    )
    return LoopAnalysisResult(result, frozen, bandwidth_hz, time.perf_counter() - t0)


class LoopAnalysisStudy:
    """The loop analysis in ``nanostage reproduce`` (one progress step)."""

    name = "loop_analysis"
    steps = 1

    def run(self, setup: Setup) -> LoopAnalysisResult:
        """Analyse the setup's controllers on its nominal stage.

        Parameters
        ----------
        setup : Setup
            The shared setup.

        Returns
        -------
        LoopAnalysisResult
            The loops.
        """
        result = run_loop_analysis(
            setup.stage,
            bandwidth_hz=setup.bandwidth_hz,
            config=setup.config,
            adaptive=setup.adaptive,
        )
        if setup.progress is not None:
            setup.progress("loop analysis")
        return result
