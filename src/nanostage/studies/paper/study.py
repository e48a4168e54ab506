"""The founding paper's study on a stage: the sine sweep and the linear move, as a result.

:func:`run_paper` runs the 27 runs of :func:`~nanostage.studies.paper.runs.paper_runs`;
:class:`Reproduction` holds their metrics and the figure runs' signals, the headline
figures (:meth:`Reproduction.headline`), and writes its tables, figures and report
section (:meth:`Reproduction.save`). :class:`PaperStudy` is its entry in the list of
studies ``nanostage reproduce`` runs.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ... import _validate as check
from ...compensators import CompensatorConfig, ObserverConfig
from ...control import PID
from ...io import atomic_write_text
from ...parallel import can_fork, parallel_map, submit_map, worker_count
from ...report.html import Section
from ...sim import SimulationResult, simulate
from ...stage import Stage
from ...trajectory import sine
from .._files import csv_text
from .._study import Setup, Side
from ..controllers import Controller, build_controller
from . import data
from .runs import PAPER_KINDS, RunOutcome, RunSpec, extra_kinds, paper_runs, run_one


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


def _run_job(job: tuple) -> RunOutcome:
    return run_one(*job)


def run_paper(
    stage: Stage | None = None,
    *,
    plant: Stage | None = None,
    config: ObserverConfig | None = None,
    adaptive: ObserverConfig | None = None,
    bandwidth_hz: float = data.DEFAULT_BANDWIDTH_HZ,
    seed: int = 0,
    workers: int | None = None,
    executor: Executor | None = None,
    progress: Callable[[RunOutcome], None] | None = None,
    pid_options: dict[str, float] | None = None,
    label: str = "default",
    others: tuple[Side, ...] = (),
    compensators: Sequence[str] | str = PAPER_KINDS,
    designs: Mapping[str, ObserverConfig | CompensatorConfig] | None = None,
) -> Reproduction:
    """Run the founding paper's study (24 sine runs, 3 linear-move runs).

    Every run uses the PID ``PID.for_stage(stage, bandwidth_hz)`` and observers built
    from ``stage`` (the nominal stage), and simulates ``plant``. Sines run for one
    start-up period plus two evaluated periods; their metrics cover the two evaluated
    periods. The linear move (10 mm with return, 1 s rests) is evaluated over its whole
    length. Independent runs go to :func:`~nanostage.parallel.parallel_map`; results do
    not depend on the number of workers.

    Parameters
    ----------
    stage : Stage, optional
        The nominal stage; ``Stage.default()`` if omitted.
    plant : Stage, optional
        The stage simulated; ``stage`` if omitted.
    config : ObserverConfig, optional
        Observer tuning with constant R; the paper's if omitted.
    adaptive : ObserverConfig, optional
        Observer tuning with velocity-scaled R; the paper's Q and R with
        ``VelocityScaledR.paper()`` if omitted.
    bandwidth_hz : float
        PID crossover (Hz).
    seed : int
        Noise seed of every run.
    workers : int, optional
        Processes to use; the machine's CPU count if omitted.
    executor : concurrent.futures.Executor, optional
        Run there instead (``workers`` is then ignored).
    progress : callable, optional
        Called with each :class:`RunOutcome` as it completes.
    pid_options : dict, optional
        Further arguments of :meth:`PID.for_stage` (a preset's PID design).
    label : str
        Name of the stage in the report and ``summary.json``.
    others : tuple of Side
        Further stages to run the same study on, in the same parallel map; their
        results are the returned study's ``others``.
    compensators : sequence of str or ``"all"``
        Compensator kinds; each but the paper's two (:data:`~.runs.PAPER_KINDS`, whose
        runs are the study's own) adds its 12 sines and its linear move, designed on the
        nominal stage by its class's ``for_stage`` (the DOB and the ESO matched to the
        Kalman observer's bandwidth), on every stage.
    designs : mapping, optional
        Kind to a file's design (:func:`~nanostage.compensators.load_design`, e.g. what
        ``nanostage tune --compensator KIND`` wrote), used instead of the kind's default
        design for those of ``compensators``.

    Returns
    -------
    Reproduction
        Metrics of every run, the figure runs' signals, and what was used.
    """
    stage = Stage.default() if stage is None else stage
    first = Side(label, stage, plant, bandwidth_hz, dict(pid_options or {}))
    reps = run_papers(
        (first, *others),
        config=config,
        adaptive=adaptive,
        seed=seed,
        workers=workers,
        executor=executor,
        progress=progress,
        compensators=compensators,
        designs=designs,
    )
    return replace(reps[0], others=tuple(reps[1:]))


def run_papers(
    sides: tuple[Side, ...],
    *,
    config: ObserverConfig | None = None,
    adaptive: ObserverConfig | None = None,
    seed: int = 0,
    workers: int | None = None,
    executor: Executor | None = None,
    progress: Callable[[RunOutcome], None] | None = None,
    compensators: Sequence[str] | str = PAPER_KINDS,
    designs: Mapping[str, ObserverConfig | CompensatorConfig] | None = None,
) -> list[Reproduction]:
    """The paper's study on several stages, every run in one parallel map.

    Parameters
    ----------
    sides : tuple of Side
        The stages (at least one).
    config, adaptive, seed, workers, executor, progress, compensators, designs
        As :func:`run_paper`.

    Returns
    -------
    list of Reproduction
        One per side, in order (``others`` empty).
    """
    jobs, assemble = _plan(sides, config, adaptive, seed, compensators, designs)
    if executor is not None:
        return start_papers(sides, executor, planned=(jobs, assemble))(progress)
    n_workers = worker_count(workers)
    t0 = time.perf_counter()
    if n_workers > 1 and can_fork():
        warm_up(sides[0], config or ObserverConfig.paper())
    done = parallel_map(_run_job, jobs, workers=n_workers, progress=progress)
    return assemble(done, time.perf_counter() - t0)


def start_papers(
    sides: tuple[Side, ...],
    executor: Executor,
    *,
    config: ObserverConfig | None = None,
    adaptive: ObserverConfig | None = None,
    seed: int = 0,
    compensators: Sequence[str] | str = PAPER_KINDS,
    designs: Mapping[str, ObserverConfig | CompensatorConfig] | None = None,
    planned: tuple | None = None,
) -> Callable[..., list[Reproduction]]:
    """:func:`run_papers` in two halves: hand the runs to ``executor`` now, collect later.

    The runs are submitted and this returns at once: the caller works on something else
    while they run (``nanostage reproduce`` its loop analysis), then calls the returned
    ``finish``.

    Parameters
    ----------
    sides : tuple of Side
        The stages (at least one).
    executor : concurrent.futures.Executor
        Where the runs go (a process pool, a Dask client's executor).
    config, adaptive, seed, compensators, designs
        As :func:`run_paper`.
    planned : tuple, optional
        The jobs already planned (by :func:`run_papers`).

    Returns
    -------
    callable
        ``finish(progress=None) -> list of Reproduction``: waits for the runs (calling
        ``progress`` with each :class:`RunOutcome`, in the runs' order) and returns one
        study per side.
    """
    jobs, assemble = planned or _plan(sides, config, adaptive, seed, compensators, designs)
    pending = submit_map(_run_job, jobs, executor)

    def finish(progress: Callable[[RunOutcome], None] | None = None) -> list[Reproduction]:
        done = pending.results(progress)
        return assemble(done, pending.wall_time_s())

    return finish


def _plan(sides, config, adaptive, seed, compensators, designs):
    """The jobs of :func:`run_papers` (longest first) and ``assemble(done, wall)``, which
    turns their outcomes into one :class:`Reproduction` per side."""
    config = ObserverConfig.paper() if config is None else config
    if adaptive is None:
        adaptive = ObserverConfig(config.Q, config.R, ObserverConfig.paper(True).r_schedule)
    seed = check.integer("seed", seed, 0, 2**32 - 1)
    extras = extra_kinds(compensators)
    designs = dict(designs or {})
    unused = sorted(set(designs) - set(extras))
    if unused:
        raise ValueError(
            f"designs are for the further compensators ({', '.join(extras) or 'none'}), "
            f"got a design for {', '.join(unused)}"
        )
    specs = paper_runs(extras)
    pids, jobs, where = [], [], []
    for n, side in enumerate(sides):
        plant = side.stage if side.plant is None else side.plant
        pid, _ = build_controller(
            Controller.PID, side.stage, side.bandwidth_hz, pid_options=side.pid_options
        )
        pids.append(pid)
        for i, spec in enumerate(specs):
            where.append((n, i))
            jobs.append(
                (
                    spec,
                    side.stage,
                    plant,
                    side.bandwidth_hz,
                    config,
                    adaptive,
                    seed,
                    side.pid_options,
                    designs.get(str(spec.controller)),
                )
            )
    # longest runs first, so the pool ends together
    order = sorted(range(len(jobs)), key=lambda j: -_cost(jobs[j][0]))

    def assemble(done: list[RunOutcome], wall: float) -> list[Reproduction]:
        outcomes: list[list[RunOutcome | None]] = [[None] * len(specs) for _ in sides]
        for j, outcome in zip(order, done, strict=True):
            n, i = where[j]
            outcomes[n][i] = outcome
        return [
            Reproduction(
                outcomes=[o for o in outcomes[n] if o is not None],
                stage=side.stage,
                plant=side.stage if side.plant is None else side.plant,
                pid=pids[n],
                config=config,
                adaptive=adaptive,
                bandwidth_hz=side.bandwidth_hz,
                seed=seed,
                wall_time_s=wall,
                label=side.label,
                pid_options=dict(side.pid_options),
                compensators=extras,
                designs=tuple(sorted(designs.items())),
            )
            for n, side in enumerate(sides)
        ]

    return [jobs[j] for j in order], assemble


def warm_up(side: Side, config: ObserverConfig) -> None:
    """Compile (or load from numba's cache) the closed loop in this process, so the
    worker processes forked afterwards inherit it instead of loading it each.

    Parameters
    ----------
    side : Side
        The stage and PID design of the run.
    config : ObserverConfig
        The observer tuning.
    """
    s0 = side.stage
    pid, _ = build_controller(Controller.PID, s0, side.bandwidth_hz, pid_options=side.pid_options)
    simulate(
        s0 if side.plant is None else side.plant,
        sine(1e-6, 100.0, 0.002, s0.control_rate),
        pid,
        config.build(s0.mass, s0.force_constant, s0.control_period),
    )


def _cost(spec: RunSpec) -> float:
    if spec.kind == "linear":
        return 60.0
    return (data.SINE_STARTUP_PERIODS + data.SINE_EVALUATED_PERIODS) / spec.frequency_hz


@dataclass(frozen=True)
class PaperStudy:
    """The founding paper's study, as ``nanostage reproduce`` runs it.

    Parameters
    ----------
    name : str
        Key of its result and its summary entries.
    steps : int
        Progress steps it reports on one stage (one per run).
    steps_per_stage : int
        Further steps per stage of ``Setup.others``.
    steps_per_compensator : int
        Further steps per compensator of ``Setup.compensators`` and stage.
    """

    name: str = "paper"
    steps: int = len(paper_runs())
    steps_per_stage: int = len(paper_runs())
    steps_per_compensator: int = len(paper_runs(("dob",))) - len(paper_runs())

    def warm_up(self, setup: Setup) -> None:
        """Load the closed loop here, for worker processes forked later (:func:`warm_up`).

        Parameters
        ----------
        setup : Setup
            The shared setup (its main stage and observer tuning).
        """
        side = Side(setup.label, setup.stage, setup.plant, setup.bandwidth_hz, setup.pid_options)
        warm_up(side, setup.config)

    def start(self, setup: Setup) -> Callable[[], Reproduction]:
        """Hand the runs to ``setup.executor`` and return at once (with none: run now).

        Parameters
        ----------
        setup : Setup
            As :meth:`run`.

        Returns
        -------
        callable
            ``finish()``: waits for the runs (reporting their progress steps) and
            returns what :meth:`run` would.
        """
        if setup.executor is None:
            result = self.run(setup)
            return lambda: result
        first = Side(
            setup.label, setup.stage, setup.plant, setup.bandwidth_hz, dict(setup.pid_options)
        )
        finish = start_papers(
            (first, *setup.others),
            setup.executor,
            config=setup.config,
            adaptive=setup.adaptive,
            seed=setup.seed,
            compensators=setup.compensators,
            designs=dict(setup.designs),
        )

        def done() -> Reproduction:
            reps = finish(_steps(setup))
            return replace(reps[0], others=tuple(reps[1:]))

        return done

    def run(self, setup: Setup) -> Reproduction:
        """Run :func:`run_paper` with the shared setup.

        Parameters
        ----------
        setup : Setup
            Stage, plant, tunings, crossover, seed, workers, progress.

        Returns
        -------
        Reproduction
            The study.
        """
        return run_paper(
            setup.stage,
            plant=setup.plant,
            config=setup.config,
            adaptive=setup.adaptive,
            bandwidth_hz=setup.bandwidth_hz,
            seed=setup.seed,
            workers=setup.workers,
            executor=setup.executor,
            progress=_steps(setup),
            pid_options=dict(setup.pid_options),
            label=setup.label,
            others=setup.others,
            compensators=setup.compensators,
            designs=dict(setup.designs),
        )


def _steps(setup: Setup) -> Callable[[RunOutcome], None] | None:
    step = setup.progress
    return None if step is None else (lambda o: step(o.spec.name))
