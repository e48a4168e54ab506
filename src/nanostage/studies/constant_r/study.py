"""Constant versus velocity-scaled R at cruise speed: when does the constant-R observer
oscillate?

The founding paper reports that on its linear move (0.4 mm/s) the friction observer with a
constant measurement variance ``R`` made the loop oscillate with about 6,000 nm of error
("stick-slip and growing measurement noise"), cured by raising ``R`` with the velocity.
The default stage does not do this. :func:`constant_r_study` runs a few named variations
of the stage, the PID and the observer on a shortened move and measures the cruise phase
(``|v_ref| > 0.95 v_max``) for the PID alone, constant R and velocity-scaled R.

The finding (``docs/calibration.md``): measurement noise, a faster observer, force ripple
and DAC steps change the constant-R error by at most about 1.5x against the adaptive R;
the oscillation needs a loop that loses stability in sliding. A friction curve that falls
at the cruise speed (Stribeck regime) is such a cause: its negative slope ``dF/dv`` is
negative damping, and the constant-R observer lowers the negative damping the loop
tolerates by about a third. :func:`critical_negative_slope` gives that tolerance from the
loop linearised about steady sliding (:func:`sliding_loop_poles`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ... import _validate as check
from ...parallel import parallel_map, submit_map
from ...report.html import Section
from ...sim import SimulationResult, simulate
from ...stage import Stage
from .._study import Setup
from ..controllers import Controller, build_controller
from ..paper import data as paper
from .conditions import Condition, default_conditions
from .cruise import DEFAULT_DISTANCE_M, CruiseOutcome, _measure, cruise_move, cruise_window


@dataclass(frozen=True, eq=False)
class ConstantRResult:
    """Outcome of :func:`constant_r_study`: metrics per run, the telling runs' signals.

    Parameters
    ----------
    conditions : tuple of Condition
        The conditions run, in order.
    outcomes : tuple of CruiseOutcome
        One per condition and controller (:class:`Controller` order).
    telling : str
        Label of the condition whose signals are kept.
    kept : dict of str to SimulationResult
        The telling condition's runs, by controller.
    kept_cruise : numpy.ndarray
        Cruise mask over the kept runs' samples.
    bandwidth_hz : float
        The study's PID crossover (conditions may override it).
    seed : int
        Noise seed of every run.
    distance : float
        Length of the move (m).
    wall_time_s : float
        Wall time of the runs (s).
    """

    conditions: tuple[Condition, ...]
    outcomes: tuple[CruiseOutcome, ...]
    telling: str
    kept: dict[str, SimulationResult] = field(repr=False)
    kept_cruise: np.ndarray = field(repr=False)
    bandwidth_hz: float
    seed: int
    distance: float
    wall_time_s: float

    def outcome(self, label: str, controller: str) -> CruiseOutcome:
        """The outcome of one condition and controller.

        Parameters
        ----------
        label : str
            Condition label.
        controller : str
            Controller name.

        Returns
        -------
        CruiseOutcome
            Its metrics.
        """
        for o in self.outcomes:
            if o.label == label and o.controller == controller:
                return o
        raise KeyError(f"no run {label!r} {controller!r}")

    def ratio(self, label: str, metric: str = "cruise_rms_nm") -> float:
        """Constant-R over adaptive-R value of ``metric`` under condition ``label``.

        Parameters
        ----------
        label : str
            Condition label.
        metric : str
            A numeric field of :class:`CruiseOutcome`.

        Returns
        -------
        float
            ``constant / adaptive``.
        """
        const = getattr(self.outcome(label, Controller.PID_KF), metric)
        return const / getattr(self.outcome(label, Controller.PID_KF_ADAPTIVE), metric)

    def rows(self) -> list[dict[str, Any]]:
        """One row per run, for tables and ``summary.json``.

        Returns
        -------
        list of dict
            ``condition, justification, controller`` and the fields of
            :class:`CruiseOutcome` (non-finite numbers as None).
        """
        why = {c.label: c.justification for c in self.conditions}
        rows = []
        for o in self.outcomes:
            row: dict[str, Any] = {
                "condition": o.label,
                "justification": why[o.label],
                "controller": o.controller,
            }
            for f in dataclasses.fields(CruiseOutcome)[2:]:
                value = getattr(o, f.name)
                if isinstance(value, float) and not math.isfinite(value):
                    value = None
                row[f.name] = value
            rows.append(row)
        return rows

    def summary(self) -> dict[str, Any]:
        """The study's entry of ``summary.json``.

        Returns
        -------
        dict
            ``{"constant_r_study": rows()}``.
        """
        return {"constant_r_study": self.rows()}

    def plot(self, path: str | Path | None = None):
        """Draw the study (see :func:`~nanostage.studies.constant_r.figures.plot_constant_r`).

        Parameters
        ----------
        path : str or pathlib.Path, optional
            Also save the figure there.

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        from .figures import plot_constant_r

        return plot_constant_r(self, path)

    def save(self, out: Path) -> Section:
        """Write ``constant_r_study.png`` into ``out``; return the report section.

        Parameters
        ----------
        out : pathlib.Path
            Folder (created if missing).

        Returns
        -------
        Section
            "Constant R at speed": the table of :meth:`rows` and the figure.
        """
        from .figures import constant_r_section

        return constant_r_section(self, out)

    def start_save(self, out: Path, executor: Executor) -> Callable[[], Section]:
        """:meth:`save` with the figure drawn on ``executor`` (a local process pool).

        Parameters
        ----------
        out : pathlib.Path
            Folder (created if missing).
        executor : concurrent.futures.Executor
            Where the figure is drawn.

        Returns
        -------
        callable
            ``finish() -> Section``: waits for the figure.
        """
        from .figures import start_constant_r_section

        return start_constant_r_section(self, out, executor)


def _run_condition(job: tuple) -> tuple[list[CruiseOutcome], dict, np.ndarray]:
    """Run one condition with each controller (a job of :func:`constant_r_study`)."""
    cond, base, plant, bw, seed, distance, keep = job
    # a condition changes the stage the controller is designed on and the plant alike
    st = cond.apply(base)
    pl = st if plant is base else cond.apply(plant)
    cbw = bw if cond.bandwidth_hz is None else cond.bandwidth_hz
    try:
        build_controller(Controller.PID, st, cbw)
    except ValueError as exc:
        # a condition this stage cannot be tuned for is recorded as skipped, not fatal
        nan = math.nan
        skipped = [
            CruiseOutcome(
                cond.label, c, cbw, nan, nan, nan, nan, nan, nan, False, reason=f"skipped: {exc}"
            )
            for c in Controller
        ]
        return skipped, {}, np.zeros(0, dtype=bool)
    ref = cruise_move(st.control_rate, distance)
    out, kept, mask = [], {}, np.zeros(0, dtype=bool)
    for controller in Controller:
        pid, compensator = build_controller(controller, st, cbw, r_scale=cond.r_scale)
        result = simulate(pl, ref, pid, compensator, seed=seed)
        mask = cruise_window(result, ref)
        out.append(_measure(cond.label, controller, cbw, result, mask, st.control_rate))
        if keep:
            kept[controller] = result
    return out, kept, mask


def constant_r_study(
    stage: Stage | None = None,
    *,
    plant: Stage | None = None,
    conditions: Sequence[Condition] | None = None,
    bandwidth_hz: float = paper.DEFAULT_BANDWIDTH_HZ,
    seed: int = 0,
    distance: float = DEFAULT_DISTANCE_M,
    workers: int | None = None,
    executor: Executor | None = None,
) -> ConstantRResult:
    """Run each condition with the PID alone, constant R and velocity-scaled R.

    Every run tracks :func:`cruise_move` (the paper's 0.4 mm/s profile, shortened to
    ``distance``) on ``plant`` with ``PID.for_stage(stage, bandwidth)`` and, for the
    observer runs,
    the paper's ``Q`` and ``R`` (times the condition's ``r_scale``) with a constant R or
    :meth:`VelocityScaledR.paper`. About 0.04 s per run for 2 mm.

    Parameters
    ----------
    stage : Stage, optional
        Nominal stage the controllers are designed on, which the conditions modify;
        ``Stage.default()`` if omitted.
    plant : Stage, optional
        The stage simulated, modified by the conditions alike; ``stage`` if omitted.
    conditions : sequence of Condition, optional
        :func:`default_conditions` if omitted.
    bandwidth_hz : float
        PID crossover (Hz) of conditions that do not set their own.
    seed : int
        Noise seed of every run.
    distance : float
        Move length (m), see :func:`cruise_move`.
    workers : int, optional
        Processes running the conditions (:func:`~nanostage.parallel.parallel_map`); the
        CPU count if omitted.
    executor : concurrent.futures.Executor, optional
        Run the conditions there instead.

    Returns
    -------
    ConstantRResult
        Metrics per run; the signals of the kept condition (the first with ``keep``, else
        the one with the largest constant/adaptive cruise RMS ratio, run again).
    """
    jobs = _jobs(stage, plant, conditions, bandwidth_hz, seed, distance)
    if executor is not None:
        return start_constant_r_study(executor, jobs=jobs)()
    t0 = time.perf_counter()
    done = parallel_map(_run_condition, jobs, workers=workers)
    return _collect(jobs, done, time.perf_counter() - t0)


def start_constant_r_study(
    executor: Executor,
    stage: Stage | None = None,
    *,
    plant: Stage | None = None,
    conditions: Sequence[Condition] | None = None,
    bandwidth_hz: float = paper.DEFAULT_BANDWIDTH_HZ,
    seed: int = 0,
    distance: float = DEFAULT_DISTANCE_M,
    jobs: list[tuple] | None = None,
) -> Callable[[], ConstantRResult]:
    """:func:`constant_r_study` in two halves: hand the conditions to ``executor`` now
    (this returns at once), collect the result with the returned ``finish()``.

    Parameters
    ----------
    executor : concurrent.futures.Executor
        Where the conditions run.
    stage, plant, conditions, bandwidth_hz, seed, distance
        As :func:`constant_r_study`.
    jobs : list of tuple, optional
        The jobs already made from them (by :func:`constant_r_study`).

    Returns
    -------
    callable
        ``finish() -> ConstantRResult``.
    """
    if jobs is None:
        jobs = _jobs(stage, plant, conditions, bandwidth_hz, seed, distance)
    pending = submit_map(_run_condition, jobs, executor)
    return lambda: _collect(jobs, pending.results(), pending.wall_time_s())


def _jobs(stage, plant, conditions, bandwidth_hz, seed, distance) -> list[tuple]:
    """The checked arguments of :func:`constant_r_study` as one job per condition."""
    base = Stage.default() if stage is None else stage
    if not isinstance(base, Stage):
        raise ValueError(f"stage must be a nanostage.Stage, got {type(base).__name__}")
    plant = base if plant is None else plant
    bw = check.positive("bandwidth_hz", bandwidth_hz, "Hz")
    seed = check.integer("seed", seed, 0, 2**32 - 1)
    conds = default_conditions() if conditions is None else tuple(conditions)
    if not conds or not all(isinstance(c, Condition) for c in conds):
        raise ValueError("conditions must be a non-empty sequence of Condition")
    labels = [c.label for c in conds]
    if len(set(labels)) != len(labels):
        raise ValueError(f"condition labels must be unique, got {labels}")
    telling = next((c for c in conds if c.keep), None)
    return [(cond, base, plant, bw, seed, distance, cond is telling) for cond in conds]


def _collect(jobs: list[tuple], done: list, wall: float) -> ConstantRResult:
    """The result of :func:`constant_r_study` from its jobs and their outcomes (``wall``:
    the jobs' wall time, s)."""
    t0 = time.perf_counter()
    conds = tuple(job[0] for job in jobs)
    _, base, plant, bw, seed, distance, _ = jobs[0]
    telling = next((job[0] for job in jobs if job[6]), None)
    outcomes: list[CruiseOutcome] = []
    kept: dict[str, SimulationResult] = {}
    kept_mask = np.zeros(0, dtype=bool)
    for out, k, mask in done:
        outcomes += out
        if k:
            kept, kept_mask = k, mask
    if not kept:
        # no kept condition, or it was skipped: the one with the largest ratio; NaN (a
        # run that never cruised, or a skipped condition) ranks last
        def score(c: Condition) -> float:
            const, adapt = (
                next(o for o in outcomes if o.label == c.label and o.controller == n)
                for n in (Controller.PID_KF, Controller.PID_KF_ADAPTIVE)
            )
            r = const.cruise_rms_nm / adapt.cruise_rms_nm
            return r if math.isfinite(r) else -math.inf

        telling = max(conds, key=score)
        _, kept, kept_mask = _run_condition((telling, base, plant, bw, seed, distance, True))
    return ConstantRResult(
        conditions=conds,
        outcomes=tuple(outcomes),
        telling=telling.label,
        kept=kept,
        kept_cruise=kept_mask,
        bandwidth_hz=bw,
        seed=seed,
        distance=float(distance),
        wall_time_s=wall + time.perf_counter() - t0,
    )


@dataclass(frozen=True)
class ConstantRStudy:
    """The constant-R study, as ``nanostage reproduce`` runs it (one progress step).

    It uses the paper's observer tuning whatever ``--observer-config`` says: its
    conditions scale the paper's R.

    Parameters
    ----------
    name : str
        Key of its result.
    steps : int
        Progress steps it reports.
    """

    name: str = "constant_r"
    steps: int = 1

    def start(self, setup: Setup) -> Callable[[], ConstantRResult]:
        """Hand the conditions to ``setup.executor`` and return at once (with none: run
        now); ``finish()`` returns what :meth:`run` would.

        Parameters
        ----------
        setup : Setup
            As :meth:`run`.

        Returns
        -------
        callable
            ``finish() -> ConstantRResult``.
        """
        if setup.executor is None:
            result = self.run(setup)
            return lambda: result
        finish = start_constant_r_study(
            setup.executor,
            setup.stage,
            plant=setup.plant,
            bandwidth_hz=setup.bandwidth_hz,
            seed=setup.seed,
        )

        def done() -> ConstantRResult:
            result = finish()
            if setup.progress is not None:
                setup.progress("constant-R study")
            return result

        return done

    def run(self, setup: Setup) -> ConstantRResult:
        """Run :func:`constant_r_study` with the shared setup.

        Parameters
        ----------
        setup : Setup
            Stage, plant, crossover, seed, workers.

        Returns
        -------
        ConstantRResult
            The study.
        """
        result = constant_r_study(
            setup.stage,
            plant=setup.plant,
            bandwidth_hz=setup.bandwidth_hz,
            seed=setup.seed,
            workers=setup.workers,
            executor=setup.executor,
        )
        if setup.progress is not None:
            setup.progress("constant-R study")
        return result
