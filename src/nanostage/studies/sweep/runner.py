"""One task of a sweep: a batch of plants, each run with every compensator and trajectory.

:func:`run_batch` is what the workers execute (a module-level function of picklable
arguments). It designs every controller on the NOMINAL stage once, builds each plant from
its index (:mod:`.sampling`), and records every run as a row; a run that raises, or a
plant whose sampled values the stage refuses, is a row with ``stable = False`` and the
reason: a fault never stops the batch. Row ``run`` of plant ``p``, trajectory ``t``,
compensator ``c`` is ``(p * trajectories + t) * compensators + c``.

With ``margins = true`` each plant's linear loop under each compensator is analysed too
(:func:`nanostage.analysis.analyze_loop` on the plant, the controllers the nominal
stage's, friction left out as in ``nanostage analyze``): the :data:`MARGINS` columns,
the same on every trajectory of the plant.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from typing import Any

from ...sim import simulate
from ..controllers import build_controller
from . import parameters, sampling
from .spec import SweepSpec

#: the metric columns of a run, after its identity and parameter columns
METRICS = (
    "nrmse_percent",
    "rms_error_nm",
    "peak_error_nm",
    "stable",
    "reason",
    "limit_cycle",
    "tracking",
)
#: the loop-analysis columns of a sweep with ``margins = true``
MARGINS = (
    "linear_stable",
    "disk_margin",
    "gain_margin_db",
    "phase_margin_deg",
    "peak_sensitivity",
)


@dataclass(frozen=True)
class BatchResult:
    """The rows of one batch and how it ran.

    Parameters
    ----------
    batch : int
        The batch's index.
    rows : dict
        Column name to list of values (see :func:`columns`), one entry per run.
    wall_s : float
        Time the batch took on its worker (s).
    worker : str
        ``host:pid`` of the process that ran it.
    first_in_process : bool
        The first batch that process ran (its time includes loading the compiled loop).
    compiled : int
        Loop specialisations the worker compiled instead of loading them from numba's
        cache (0 when the cache is reused).
    timings : list of float
        Wall time of each run (s), in run order.
    """

    batch: int
    rows: dict[str, list[Any]]
    wall_s: float
    worker: str
    first_in_process: bool = False
    compiled: int = 0
    timings: list[float] = field(default_factory=list)


def columns(spec: SweepSpec) -> list[str]:
    """The column names of ``runs.parquet``, in order.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.

    Returns
    -------
    list of str
        ``run, plant, trajectory, compensator``, the parameters, ``noise_seed``,
        :data:`METRICS` and, with ``margins``, :data:`MARGINS`.
    """
    return [
        "run",
        "plant",
        "trajectory",
        "compensator",
        *(n for n, _ in spec.uncertain),
        "noise_seed",
        *METRICS,
        *(MARGINS if spec.margins else ()),
    ]


_RAN_BEFORE = False


def _compiled_count() -> int:
    """Loop specialisations compiled in this process rather than loaded from the cache."""
    from ...sim import _loop

    return int(sum(getattr(_loop.closed_loop.stats, "cache_misses", {}).values()))


#: per worker process: the controllers and references of the last sweeps seen, by hash
_PREPARED: dict[str, tuple[list, list]] = {}


def _prepared(spec: SweepSpec) -> tuple[list, list]:
    """The controller side of every compensator, designed on the NOMINAL stage (never on
    a plant), and every reference: made once per worker process and sweep, not per batch
    (the observer's design solves a Riccati equation)."""
    key = spec.digest()
    if key not in _PREPARED:
        nominal = spec.stage
        controllers = [
            build_controller(
                spec.controller(name),
                nominal,
                spec.bandwidth_hz,
                config=spec.observer,
                adaptive=spec.adaptive,
                pid_options=dict(spec.pid_options),
            )
            for name in spec.compensators
        ]
        references = [t.build(nominal.control_rate) for t in spec.trajectories]
        if len(_PREPARED) >= 4:
            _PREPARED.clear()
        _PREPARED[key] = (controllers, references)
    return _PREPARED[key]


def batch_plants(spec: SweepSpec, batch: int) -> range:
    """The plant indices of batch ``batch``.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    batch : int
        ``0 <= batch < spec.batches``.

    Returns
    -------
    range
        Consecutive plant indices.
    """
    lo = batch * spec.batch_size
    return range(lo, min(lo + spec.batch_size, spec.plants))


def run_batch(spec: SweepSpec, batch: int) -> BatchResult:
    """Run every plant of batch ``batch`` with every compensator and trajectory.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    batch : int
        The batch's index.

    Returns
    -------
    BatchResult
        One row per run, in run order.
    """
    global _RAN_BEFORE
    first = not _RAN_BEFORE
    _RAN_BEFORE = True
    t0 = time.perf_counter()
    base = spec.plant_base
    controllers, references = _prepared(spec)
    rows: dict[str, list[Any]] = {c: [] for c in columns(spec)}
    timings: list[float] = []
    n_traj, n_comp = len(spec.trajectories), len(spec.compensators)
    for p in batch_plants(spec, batch):
        values = sampling.plant_values(spec, p)
        seed = sampling.noise_seed(spec.seed, p)
        try:
            plant = parameters.apply(base, values)
            invalid = ""
        except ValueError as exc:
            plant, invalid = None, f"invalid plant: {exc}"
        margins = [_margins(plant, pid, comp) for pid, comp in controllers] if spec.margins else []
        for ti, (traj, (ref, end, start)) in enumerate(
            zip(spec.trajectories, references, strict=True)
        ):
            for ci, (name, (pid, comp)) in enumerate(
                zip(spec.compensators, controllers, strict=True)
            ):
                rows["run"].append((p * n_traj + ti) * n_comp + ci)
                rows["plant"].append(p)
                rows["trajectory"].append(traj.name)
                rows["compensator"].append(name)
                for key, value in values.items():
                    rows[key].append(value)
                rows["noise_seed"].append(seed)
                t1 = time.perf_counter()
                metrics = (
                    _failed(invalid)
                    if plant is None
                    else _run(plant, ref, end, start, pid, comp, seed)
                )
                timings.append(time.perf_counter() - t1)
                for key in METRICS:
                    rows[key].append(metrics[key])
                if margins:
                    for key, value in margins[ci].items():
                        rows[key].append(value)
    return BatchResult(
        batch=batch,
        rows=rows,
        wall_s=time.perf_counter() - t0,
        worker=f"{os.uname().nodename}:{os.getpid()}",
        first_in_process=first,
        compiled=_compiled_count(),
        timings=timings,
    )


def _failed(reason: str) -> dict[str, Any]:
    nan = math.nan
    return {
        "nrmse_percent": nan,
        "rms_error_nm": nan,
        "peak_error_nm": nan,
        "stable": False,
        "reason": reason,
        "limit_cycle": False,
        "tracking": None,
    }


def _margins(plant, pid, comp) -> dict[str, Any]:
    """The :data:`MARGINS` of the plant's linear loop (NaN and None for no plant)."""
    none = {"linear_stable": None, **{k: math.nan for k in MARGINS[1:]}}
    if plant is None:
        return none
    from ...analysis import analyze_loop

    try:
        a = analyze_loop(plant, pid, comp)
    except Exception:  # a fault is a row, never the end of a sweep
        return none
    return {
        "linear_stable": bool(a.stable),
        "disk_margin": _finite(a.disk_margin),
        "gain_margin_db": _finite(a.gain_margin_db),
        "phase_margin_deg": _finite(a.phase_margin_deg),
        # the peak of |S| of an unstable loop is not a figure of it
        "peak_sensitivity": _finite(a.peak_sensitivity) if a.stable else math.nan,
    }


def _finite(x: float) -> float:
    return float(x) if math.isfinite(x) else math.nan


def _run(plant, ref, end, start, pid, comp, seed) -> dict[str, Any]:
    """One closed-loop run's metrics over its window; an exception becomes the reason."""
    try:
        result = simulate(plant, ref, pid, comp, seed=seed, duration=end, metric_start=start)
        stable, reason = bool(result.stable), result.reason
        if stable and result.limit_cycle and result.tracking is False:
            # bounded only by a nonlinearity (current limit, DAC, friction): the loop
            # oscillates instead of following the reference, as a loop unstable at small
            # signal does (a 150 Hz mode under the 80 Hz PID, docs/analysis.md)
            hz = result.verdicts(start).limit_cycle_hz
            stable, reason = False, f"limit cycle at {hz:.4g} Hz, not tracking"
        errors = result.tracking_errors(start)
        return {
            "nrmse_percent": _finite(errors.nrmse_percent),
            "rms_error_nm": _finite(errors.rms * 1e9),
            "peak_error_nm": _finite(errors.peak * 1e9),
            "stable": stable,
            "reason": reason,
            "limit_cycle": bool(result.limit_cycle),
            "tracking": result.tracking,
        }
    except Exception as exc:  # a fault is a row, never the end of a sweep
        return _failed(f"failed: {type(exc).__name__}: {exc}")


def rerun(spec: SweepSpec, run: int):
    """Simulate run ``run`` again and return its whole :class:`~nanostage.SimulationResult`
    (the worst cases' traces: the run is deterministic, so it is the one in the table).

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    run : int
        The run's index.

    Returns
    -------
    tuple
        ``(result, start)``: the result (None if the plant is invalid) and the start of
        the metric window (s).
    """
    n_traj, n_comp = len(spec.trajectories), len(spec.compensators)
    p, rest = divmod(run, n_traj * n_comp)
    ti, ci = divmod(rest, n_comp)
    nominal = spec.stage
    pid, comp = build_controller(
        spec.controller(spec.compensators[ci]),
        nominal,
        spec.bandwidth_hz,
        config=spec.observer,
        adaptive=spec.adaptive,
        pid_options=dict(spec.pid_options),
    )
    ref, end, start = spec.trajectories[ti].build(nominal.control_rate)
    try:
        plant = parameters.apply(spec.plant_base, sampling.plant_values(spec, p))
    except ValueError:
        return None, start
    seed = sampling.noise_seed(spec.seed, p)
    return simulate(plant, ref, pid, comp, seed=seed, duration=end, metric_start=start), start
