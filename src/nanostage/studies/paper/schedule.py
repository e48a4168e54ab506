"""Running the founding paper's study: :func:`run_paper` (one stage), :func:`run_papers`
(several, in one parallel map), :func:`start_papers` (the runs handed to an executor now,
collected later) and :class:`PaperStudy`, its entry in the studies ``nanostage
reproduce`` runs.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, replace

from ... import _validate as check
from ...compensators import CompensatorConfig, ObserverConfig
from ...parallel import can_fork, parallel_map, submit_map, worker_count
from ...sim import simulate
from ...stage import Stage
from ...trajectory import sine
from .._study import Setup, Side
from ..controllers import Controller, build_controller
from . import data
from .runs import PAPER_KINDS, RunOutcome, RunSpec, extra_kinds, paper_runs, run_one
from .study import Reproduction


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
