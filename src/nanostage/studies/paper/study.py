"""The founding paper's study on a stage, as a result.

:class:`Reproduction` holds the metrics of the runs of
:func:`~nanostage.studies.paper.runs.paper_runs` and the figure runs' signals, the headline
figures (:meth:`Reproduction.headline`), and writes its tables, figures and report
section (:meth:`Reproduction.save`). Running them is
:func:`~nanostage.studies.paper.schedule.run_paper`'s.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ...compensators import ObserverConfig
from ...control import PID
from ...io import atomic_write_text
from ...report.html import Section
from ...sim import SimulationResult
from ...stage import Stage
from .._files import csv_text
from ..controllers import Controller
from . import data
from .runs import RunOutcome


@dataclass(frozen=True)
class Reproduction:
    """The study's outcome: every run's metrics, the kept signals, what was used.

    Parameters
    ----------
    outcomes : list of RunOutcome
        One per run of :func:`paper_runs`, in that order.
    stage : Stage
        The nominal stage the controllers are designed on.
    plant : Stage
        The stage simulated (``stage`` unless given).
    pid : PID
        The controller, ``PID.for_stage(stage, bandwidth_hz)``.
    config : ObserverConfig
        Observer tuning (constant R).
    adaptive : ObserverConfig
        Observer tuning (adaptive R).
    bandwidth_hz : float
        PID crossover.
    seed : int
        Noise seed.
    wall_time_s : float
        Wall time of the runs (s; shared by the sides run together).
    label : str
        Name of the stage in the report and ``summary.json`` (``"default"``, a preset's
        name, ``"stage"`` for a ``--stage`` file).
    pid_options : dict
        Further arguments of :meth:`PID.for_stage` the PID was designed with.
    others : tuple of Reproduction
        The same study on other stages, shown beside this one (``reproduce``'s side by
        side); empty for a single stage.
    compensators : tuple of str
        The compensator kinds run beside the paper's controllers
        (:func:`~nanostage.studies.paper.runs.extra_kinds`); their rows follow the
        paper's in the tables, labelled by kind.
    designs : tuple of (str, ObserverConfig or CompensatorConfig)
        The further kinds run with a file's design instead of their default one.
    """

    outcomes: list[RunOutcome]
    stage: Stage
    plant: Stage
    pid: PID
    config: ObserverConfig
    adaptive: ObserverConfig
    bandwidth_hz: float
    seed: int
    wall_time_s: float
    label: str = "default"
    pid_options: dict[str, float] = field(default_factory=dict)
    others: tuple[Reproduction, ...] = ()
    compensators: tuple[str, ...] = ()
    designs: tuple[tuple[str, Any], ...] = ()

    def sine_rows(self) -> list[dict[str, Any]]:
        """Rows of ``sine_nrmse.csv``.

        Returns
        -------
        list of dict
            ``frequency_hz, amplitude_nm, controller, nrmse_percent, rms_error_nm,
            peak_error_nm`` per sine run.
        """
        return [
            {
                "frequency_hz": o.spec.frequency_hz,
                "amplitude_nm": o.spec.amplitude_m * 1e9,
                "controller": o.spec.controller,
                "nrmse_percent": o.nrmse_percent,
                "rms_error_nm": o.rms_error_nm,
                "peak_error_nm": o.peak_error_nm,
            }
            for o in self.outcomes
            if o.spec.kind == "sine"
        ]

    def linear_rows(self) -> list[dict[str, Any]]:
        """Rows of ``linear.csv``.

        Returns
        -------
        list of dict
            ``controller, nrmse_percent, rms_error_nm, peak_error_nm,
            peak_to_reversal_s, stable`` per run.
        """
        return [
            {
                "controller": o.spec.controller,
                "nrmse_percent": o.nrmse_percent,
                "rms_error_nm": o.rms_error_nm,
                "peak_error_nm": o.peak_error_nm,
                "peak_to_reversal_s": o.peak_to_reversal_s,
                "stable": o.stable,
            }
            for o in self.outcomes
            if o.spec.kind == "linear"
        ]

    def nrmse(
        self, kind: str, controller: str, frequency_hz: float = 0.0, amplitude_m: float = 0.0
    ) -> float:
        """NRMSE (%) of one run of the study.

        Parameters
        ----------
        kind : str
            ``"sine"`` or ``"linear"``.
        controller : Controller or str
            The controller.
        frequency_hz : float
            Sine frequency (Hz).
        amplitude_m : float
            Sine amplitude (m).

        Returns
        -------
        float
            The run's NRMSE (%).
        """
        return self._outcome(kind, controller, frequency_hz, amplitude_m).nrmse_percent

    def _outcome(self, kind, controller, frequency_hz=0.0, amplitude_m=0.0) -> RunOutcome:
        for o in self.outcomes:
            s = o.spec
            if (
                s.kind == kind
                and s.controller == controller
                and (
                    kind == "linear"
                    or (
                        np.isclose(s.frequency_hz, frequency_hz)
                        and np.isclose(s.amplitude_m, amplitude_m)
                    )
                )
            ):
                return o
        raise KeyError(f"no run {kind} {controller} {frequency_hz} {amplitude_m}")

    def result(self, kind: str, controller: str) -> SimulationResult:
        """The kept signals of a figure run (the 0.5 Hz / 2000 nm sine or the move).

        Parameters
        ----------
        kind : str
            ``"sine"`` or ``"linear"``.
        controller : Controller or str
            The controller.

        Returns
        -------
        SimulationResult
            The whole run.
        """
        o = self._outcome(kind, controller, 0.5, 2e-6)
        if o.result is None:  # pragma: no cover - paper_runs keeps these
            raise KeyError(f"run {kind} {controller} was not kept")
        return o.result

    def sine_pairs(self) -> list[tuple[float, float, float, float]]:
        """``(frequency_hz, amplitude_m, pid_nrmse, pid+kf_nrmse)`` over the paper's grid.

        Returns
        -------
        list of tuple
            One per grid point, frequencies outermost.
        """
        return [
            (
                f,
                a,
                self.nrmse("sine", Controller.PID, f, a),
                self.nrmse("sine", Controller.PID_KF, f, a),
            )
            for f in data.SINE_FREQUENCIES_HZ
            for a in data.SINE_AMPLITUDES_M
        ]

    def headline(self) -> dict[str, Any]:
        """The study's headline figures for ``summary.json``.

        Returns
        -------
        dict
            NRMSE at 0.5 Hz / 2000 nm, the linear move's NRMSE per controller and the
            ratios.
        """
        pid = self.nrmse("sine", Controller.PID, 0.5, 2e-6)
        kf = self.nrmse("sine", Controller.PID_KF, 0.5, 2e-6)
        lin = {row["controller"]: row["nrmse_percent"] for row in self.linear_rows()}
        sine_ratios = [pid_ / kf_ for _, _, pid_, kf_ in self.sine_pairs()]
        return {
            "sine_0p5hz_2000nm_nrmse_percent": {"pid": pid, "pid+kf": kf},
            "sine_0p5hz_2000nm_ratio": pid / kf,
            "sine_ratio_min": min(sine_ratios),
            "sine_ratio_max": max(sine_ratios),
            "linear_nrmse_percent": lin,
            "linear_ratio_constant_r": lin[Controller.PID] / lin[Controller.PID_KF],
            "linear_ratio_adaptive_r": lin[Controller.PID] / lin[Controller.PID_KF_ADAPTIVE],
            "all_stable": all(o.stable for o in self.outcomes),
            "runs_in_a_limit_cycle": [o.spec.name for o in self.outcomes if o.limit_cycle],
            "runs_not_tracking": [o.spec.name for o in self.outcomes if o.tracking is False],
            # only with further compensators: the default summary stays as it was
            **({"compensators": self._compensator_headline()} if self.compensators else {}),
        }

    def _compensator_headline(self) -> dict[str, Any]:
        designs = dict(self.designs)
        out = {}
        for kind in self.compensators:
            sines = [r["nrmse_percent"] for r in self.sine_rows() if r["controller"] == kind]
            out[kind] = {
                "sine_0p5hz_2000nm_nrmse_percent": self.nrmse("sine", kind, 0.5, 2e-6),
                "sine_geometric_mean_nrmse_percent": float(np.exp(np.mean(np.log(sines)))),
                "linear_nrmse_percent": self.nrmse("linear", kind),
                "all_stable": all(o.stable for o in self.outcomes if o.spec.controller == kind),
                "design": designs[kind].to_dict() if kind in designs else "default",
            }
        return out

    def summary(self) -> dict[str, Any]:
        """The study's entries of ``summary.json``: headline, comparison, what was used.

        Returns
        -------
        dict
            JSON-ready; ``"stage"`` is the nominal stage, ``"plant"`` the simulated one.
        """
        from .comparison import comparison_rows, verdict_counts

        rows = comparison_rows(self)
        stages = {}
        for rep in (self, *self.others):
            side_rows = rows if rep is self else comparison_rows(rep)
            stages[rep.label] = {
                "verdicts": verdict_counts(side_rows),
                **rep.headline(),
                "comparison_with_paper": side_rows,
                "bandwidth_hz": rep.bandwidth_hz,
                "pid_options": dict(rep.pid_options),
                "controller": _pid_dict(rep.pid),
                "stage": rep.stage.to_dict(),
                "plant": rep.plant.to_dict(),
            }
        return {
            **self.headline(),
            "stage_label": self.label,
            "verdicts": verdict_counts(rows),
            "comparison_with_paper": rows,
            "stages": stages,
            "sine_metric_window": "periods 2-3 of 3 (the first period is the start-up transient)",
            "linear_metric_window": "the whole move, rests included",
            "bandwidth_hz": self.bandwidth_hz,
            "seed": self.seed,
            "observer": {
                "constant": self.config.to_dict()["observer"],
                "adaptive": self.adaptive.to_dict()["observer"],
            },
            "pid_options": dict(self.pid_options),
            "controller": _pid_dict(self.pid),
            "stage": self.stage.to_dict(),
            "plant": self.plant.to_dict(),
        }

    def save(self, out: Path) -> Section:
        """Write the figures, ``sine_nrmse.csv`` and ``linear.csv``; return the section.

        Parameters
        ----------
        out : pathlib.Path
            Folder to write into (created if missing).

        Returns
        -------
        Section
            The study's part of ``report.html`` (header, comparison, tables, figures).
        """
        return self.start_save(out)()

    def start_save(self, out: Path, executor: Executor | None = None) -> Callable[[], Section]:
        """:meth:`save` in two halves: the figures go to ``executor`` now, ``finish()``
        writes the rest and waits for them.

        Parameters
        ----------
        out : pathlib.Path
            Folder to write into (created if missing).
        executor : concurrent.futures.Executor, optional
            A local process pool to draw the figures in (they are written into ``out``
            there); without one they are drawn by a pool made here, before this returns.

        Returns
        -------
        callable
            ``finish() -> Section``, the study's part of ``report.html``.
        """
        from .figures import save_paper_figures, start_paper_figures
        from .section import paper_section

        out = Path(out)
        if executor is None:
            figures = save_paper_figures(self, out)

            def wait() -> None:
                return None

        else:
            figures, wait = start_paper_figures(self, out, executor)

        def finish() -> Section:
            atomic_write_text(out / "sine_nrmse.csv", csv_text(self.sine_rows()))
            atomic_write_text(out / "linear.csv", csv_text(self.linear_rows()))
            drawn = dict(figures)
            if self.compensators:
                from .compensators import save_compensator_figure

                drawn["compensators"] = save_compensator_figure(self, out / "compensators.png")
            section = paper_section(self, drawn)
            wait()
            return section

        return finish


def _pid_dict(pid: PID) -> dict[str, float]:
    return {
        "kp": pid.kp,
        "ki": pid.ki,
        "kd": pid.kd,
        "derivative_cutoff_hz": pid.derivative_cutoff_hz,
        "nonlinear_gain": pid.nonlinear_gain,
        "nonlinear_width": pid.nonlinear_width,
    }
