"""The small protocol every study follows, and what :func:`~nanostage.reproduce` runs it with.

A study is an object with a ``name``, the number of progress ``steps`` it reports and
``run(setup) -> result``; the result offers ``summary()`` (its entries of
``summary.json``) and ``save(out) -> Section`` (writes its tables and figures into ``out``
and returns its section of ``report.html``). Adding a study to ``nanostage reproduce`` is
its folder under ``studies/`` and one line in :data:`nanostage.studies.suite.STUDIES`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from ..compensators import ObserverConfig
from ..report.html import Section
from ..stage import Stage
from .controllers import DEFAULT_BANDWIDTH_HZ

#: the ``id`` of the constant-R study's section in ``report.html`` (the paper study's
#: comparison links its constant-R row there)
CONSTANT_R_ANCHOR = "constant-r"


@dataclass(frozen=True)
class Side:
    """A further stage a study runs on beside the main one (``reproduce``'s side by side).

    Parameters
    ----------
    label : str
        Its name in the report and ``summary.json``.
    stage : Stage
        Nominal stage.
    plant : Stage, optional
        Simulated stage; ``stage`` if omitted.
    bandwidth_hz : float
        PID crossover (Hz).
    pid_options : mapping
        Further arguments of :meth:`~nanostage.PID.for_stage`.
    """

    label: str
    stage: Stage
    plant: Stage | None = None
    bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ
    pid_options: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Setup:
    """What the studies of ``reproduce`` share.

    Parameters
    ----------
    stage : Stage
        The nominal stage every controller is designed on.
    plant : Stage, optional
        The stage simulated; ``stage`` if omitted.
    config : ObserverConfig
        Observer tuning with constant R.
    adaptive : ObserverConfig
        Observer tuning with velocity-scaled R.
    bandwidth_hz : float
        PID crossover (Hz).
    seed : int
        Noise seed of every run.
    workers : int, optional
        Processes (see :func:`nanostage.parallel.parallel_map`).
    executor : concurrent.futures.Executor, optional
        Where to run the simulations instead of a local pool.
    progress : callable, optional
        Called with a short text after each progress step.
    label : str
        Name of the main stage in the report and ``summary.json``.
    pid_options : mapping
        Further arguments of :meth:`~nanostage.PID.for_stage` for the main stage.
    others : tuple of Side
        Further stages shown beside the main one by the studies that compare stages
        (the paper study); the others run on the main stage only.
    compensators : tuple of str
        Compensator kinds the paper study runs beside its own controllers (empty: the
        paper's only).
    designs : mapping
        Kind (of ``compensators``) to a file's design used instead of its default one.
    """

    stage: Stage
    plant: Stage | None = None
    config: ObserverConfig = field(default_factory=ObserverConfig.paper)
    adaptive: ObserverConfig = field(default_factory=lambda: ObserverConfig.paper(True))
    bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ
    seed: int = 0
    workers: int | None = None
    executor: Executor | None = None
    progress: Callable[[str], None] | None = None
    label: str = "default"
    pid_options: Mapping[str, float] = field(default_factory=dict)
    others: tuple[Side, ...] = ()
    compensators: tuple[str, ...] = ()
    designs: Mapping[str, Any] = field(default_factory=dict)


class StudyResult(Protocol):
    """What a study's run returns."""

    def summary(self) -> dict[str, Any]:
        """Entries of ``summary.json`` (JSON-ready)."""
        ...

    def save(self, out: Path) -> Section:
        """Write tables and figures into the folder ``out``; return the report section."""
        ...


class Study(Protocol):
    """A study ``nanostage reproduce`` runs: ``name``, progress ``steps``, ``run``."""

    name: str
    steps: int

    def run(self, setup: Setup) -> StudyResult:
        """Run the study."""
        ...
