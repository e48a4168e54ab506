"""``nanostage reproduce`` in Python: every study of :data:`STUDIES`, one summary, one report.

:func:`reproduce` runs each study of :data:`STUDIES` with one shared
:class:`~nanostage.studies._study.Setup` (nominal stage, plant, observer tunings, PID
crossover, seed, workers), merges their summaries into ``summary.json`` and, with ``out``,
writes every file: each study's tables and figures (``result.save(out)``), the summary
and ``report.html`` made of the studies' sections. Adding a study is its folder under
``studies/`` and one line in :data:`STUDIES`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Executor
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .._version import __version__
from ..compensators import ObserverConfig
from ..io import atomic_write_text, staged_directory
from ..parallel import can_fork, process_pool, worker_count
from ..report.html import Section, write_page
from ..stage import Stage
from ._study import Setup, Side, Study, StudyResult
from .constant_r import ConstantRStudy
from .controllers import DEFAULT_BANDWIDTH_HZ
from .loop_analysis import LoopAnalysisStudy
from .paper import PaperStudy
from .paper.runs import extra_kinds

#: the studies ``nanostage reproduce`` runs, in the order of the report (one line each)
STUDIES: tuple[Study, ...] = (
    PaperStudy(),
    ConstantRStudy(),
    LoopAnalysisStudy(),
)

TITLE = "nanostage reproduce: the founding paper's study on the simulated stage"


@dataclass(frozen=True)
class Reproduced:
    """The outcome of :func:`reproduce`: each study's result and the merged summary.

    Parameters
    ----------
    results : dict of str to StudyResult
        By study name (``"paper"``, ``"constant_r"``), in the order of :data:`STUDIES`.
    summary : dict
        The contents of ``summary.json``.
    sections : list of Section
        The report's sections, filled by :meth:`save`.
    workers : int, optional
        Processes of the pool :meth:`save` draws the figures in, the CPU count if
        omitted (1: no pool, each study saves as its ``save`` does).
    """

    results: dict[str, StudyResult]
    summary: dict[str, Any]
    sections: list[Section] = field(default_factory=list)
    workers: int | None = None

    def __getitem__(self, name: str) -> StudyResult:
        """The result of one study, e.g. ``reproduced["paper"]``."""
        return self.results[name]

    def save(self, out: Path) -> Path:
        """Write every file of ``nanostage reproduce`` into ``out``, all or nothing.

        Each study's files (``result.save``), ``summary.json`` and ``report.html``. The
        studies that can (``start_save``) hand their figures to a process pool of
        ``workers`` forked here first, and the others save in this process meanwhile.

        Parameters
        ----------
        out : pathlib.Path
            The output folder (created; files already there are replaced).

        Returns
        -------
        pathlib.Path
            ``out``.
        """
        wall = {name: getattr(r, "wall_time_s", None) for name, r in self.results.items()}
        with (
            staged_directory(out, meta={"wall_time_s": wall}) as staged,
            process_pool(self.workers) as pool,
        ):
            # the paper's many short figures queued last, so that the workers end together
            started = {
                name: r.start_save(staged, pool)
                for name, r in reversed(self.results.items())
                if pool is not None and hasattr(r, "start_save")
            }
            saved = {n: r.save(staged) for n, r in self.results.items() if n not in started}
            sections = [started[n]() if n in started else saved[n] for n in self.results]
            self.sections[:] = sections
            text = json.dumps(self.summary, indent=2, default=str) + "\n"
            atomic_write_text(staged / "summary.json", text)
            meta = f"nanostage {self.summary['nanostage_version']}"
            write_page(staged / "report.html", TITLE, sections, meta=meta)
        return Path(out)


@contextmanager
def _pool(studies: tuple[Study, ...], setup: Setup) -> Iterator[Setup]:
    """``setup`` with one process pool that every study shares, unless it has an
    executor, one worker or no ``fork`` (then as it is).

    The studies' ``warm_up`` runs here first: the pool forks its workers at the first
    job, and they inherit what it loaded (numba's compiled loop) instead of each loading
    it again.
    """
    if setup.executor is not None or worker_count(setup.workers) <= 1 or not can_fork():
        yield setup
        return
    for study in studies:
        if hasattr(study, "warm_up"):
            study.warm_up(setup)
    with process_pool(setup.workers) as pool:
        yield replace(setup, executor=pool)


def _run(studies: tuple[Study, ...], setup: Setup) -> dict[str, StudyResult]:
    """Every study's result, by name in the studies' order.

    The studies that can (``start``) hand their jobs to the shared executor first; the
    others then run here while those jobs run (the loop analysis beside the
    simulations); last the started ones are collected.
    """
    started = {s.name: s.start(setup) for s in studies if hasattr(s, "start")}
    ran = {s.name: s.run(setup) for s in studies if s.name not in started}
    return {s.name: started[s.name]() if s.name in started else ran[s.name] for s in studies}


def side_from_preset(name: str) -> Side:
    """A :class:`Side` for ``others`` from a preset (:func:`nanostage.presets.load`).

    Parameters
    ----------
    name : str
        Preset name, e.g. ``"paper-calibrated"``.

    Returns
    -------
    Side
        The preset's stage (as nominal stage and plant) and PID design.
    """
    from .. import presets

    stage, pid = presets.load(name)
    options = {k: v for k, v in pid.items() if k != "bandwidth_hz"}
    return Side(name, stage, None, pid["bandwidth_hz"], options)


def progress_steps(
    studies: tuple[Study, ...] = STUDIES, others: int = 0, compensators: int = 0
) -> int:
    """Progress steps :func:`reproduce` reports: the sum over the studies.

    Parameters
    ----------
    studies : tuple of Study
        The studies run.
    others : int
        Stages beside the main one (``reproduce``'s ``others``).
    compensators : int
        Compensator kinds run beside the paper's (``reproduce``'s ``compensators``, less
        the paper's two).

    Returns
    -------
    int
        The number of progress calls.
    """
    return sum(
        study.steps
        + others * getattr(study, "steps_per_stage", 0)
        + compensators * (1 + others) * getattr(study, "steps_per_compensator", 0)
        for study in studies
    )


def reproduce(
    stage: Stage | None = None,
    *,
    plant: Stage | None = None,
    config: ObserverConfig | None = None,
    adaptive: ObserverConfig | None = None,
    bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ,
    seed: int = 0,
    workers: int | None = None,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
    out: Path | None = None,
    studies: tuple[Study, ...] = STUDIES,
    label: str = "default",
    pid_options: dict[str, float] | None = None,
    others: tuple[Side, ...] = (),
    compensators: Sequence[str] | str = ("kalman", "kalman-adaptive"),
    designs: Mapping[str, Any] | None = None,
) -> Reproduced:
    """Run the studies of ``nanostage reproduce`` and, with ``out``, write all its files.

    Parameters
    ----------
    stage : Stage, optional
        The nominal stage every controller is designed on; ``Stage.default()`` if omitted.
    plant : Stage, optional
        The stage simulated; ``stage`` if omitted.
    config : ObserverConfig, optional
        Observer tuning with constant R; the paper's if omitted.
    adaptive : ObserverConfig, optional
        Observer tuning with velocity-scaled R; ``config``'s Q and R with the paper's law
        if omitted.
    bandwidth_hz : float
        PID crossover (Hz).
    seed : int
        Noise seed of every run.
    workers : int, optional
        Processes (:func:`~nanostage.parallel.parallel_map`); the CPU count if omitted.
    executor : concurrent.futures.Executor, optional
        Run the simulations there instead of a local pool.
    progress : callable, optional
        Called with a short text after each of :func:`progress_steps` steps.
    out : pathlib.Path, optional
        Write ``sine_nrmse.csv``, ``linear.csv``, the figures, ``summary.json`` and
        ``report.html`` there (:meth:`Reproduced.save`).
    studies : tuple of Study
        The studies to run; :data:`STUDIES` by default.
    label : str
        Name of the stage in the report and ``summary.json``.
    pid_options : dict, optional
        Further arguments of :meth:`~nanostage.PID.for_stage` (a preset's PID design,
        :func:`nanostage.presets.load`).
    others : tuple of Side
        Further stages the paper study runs on and shows beside the main one (in the
        same parallel map), e.g. ``Side("paper-calibrated", *presets.load(...))``; see
        :func:`side_from_preset`.
    compensators : sequence of str or ``"all"``
        Compensator kinds the paper study runs beside its own controllers (the sines and
        the linear move, each kind's default design on the nominal stage); the paper's
        ``kalman`` and ``kalman-adaptive`` add nothing (their runs are the study's own).
    designs : mapping, optional
        Kind of ``compensators`` to a file's design (``observer.toml`` or
        ``compensator.toml`` read by :func:`~nanostage.compensators.load_design`) used
        instead of the kind's default design.

    Returns
    -------
    Reproduced
        Every study's result and the summary.

    Examples
    --------
    >>> import nanostage
    >>> rep = nanostage.reproduce(out=Path("reproduction"))  # doctest: +SKIP
    >>> rep.summary["sine_0p5hz_2000nm_ratio"]  # doctest: +SKIP
    16.1...
    """
    stage = Stage.default() if stage is None else stage
    config = ObserverConfig.paper() if config is None else config
    if adaptive is None:
        adaptive = ObserverConfig(config.Q, config.R, ObserverConfig.paper(True).r_schedule)
    setup = Setup(
        stage=stage,
        plant=stage if plant is None else plant,
        config=config,
        adaptive=adaptive,
        bandwidth_hz=bandwidth_hz,
        seed=seed,
        workers=workers,
        executor=executor,
        progress=progress,
        label=label,
        pid_options=dict(pid_options or {}),
        others=tuple(others),
        compensators=extra_kinds(compensators),
        designs=dict(designs or {}),
    )
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    # one BLAS thread: the workers take the cores (see nanostage.parallel._worker_init);
    # SciPy's OpenBLAS (not NumPy's) is loaded first, so that the limit holds it too
    with threadpool_limits(limits=1, user_api="blas"):
        with _pool(studies, setup) as shared:
            results = _run(studies, shared)
        summary: dict[str, Any] = {"nanostage_version": __version__}
        for result in results.values():
            summary.update(result.summary())
        reproduced = Reproduced(results, summary, workers=workers)
        if out is not None:
            reproduced.save(out)
    return reproduced
