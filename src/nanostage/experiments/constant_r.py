"""Constant versus velocity-scaled R at cruise speed: when does the constant-R observer oscillate?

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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import _validate as check
from ..compensators import KalmanFrictionObserver
from ..control import PID
from ..friction import GMS, FrictionModel
from ..sim import SimulationResult, simulate
from ..stage import Stage
from ..trajectory import Trajectory, point_to_point
from . import paper
from .sliding_stability import critical_negative_slope, sliding_loop_poles  # noqa: F401

#: the controllers compared, as in :data:`nanostage.experiments.paper.CONTROLLERS`
CONTROLLERS = paper.CONTROLLERS
#: the cruise window: samples with ``|v_ref| > CRUISE_FRACTION * v_max``
CRUISE_FRACTION = 0.95
#: length of the shortened move (m): about 2.7 s at 0.4 mm/s
DEFAULT_DISTANCE_M = 2e-3
#: rest before and after the move (s)
DWELL_S = 0.2
#: name of the figure written by :meth:`ConstantRStudy.save_figures`
FIGURE_NAME = "constant_r_study"
CAPTION = (
    "Constant R at speed: (a) true tracking error in the cruise phase of the shortened "
    "linear move under the most telling condition, constant vs velocity-scaled R; (b) "
    "cruise-phase RMS of the measured error per condition and controller."
)


def friction_slope(model: FrictionModel, velocity: float) -> float:
    """Slope ``dF/dv`` of the steady-state friction curve at ``velocity`` (N s/m).

    Central difference of ``model.steady_state`` over ``+-1e-3 |velocity|``. Negative
    values (the Stribeck regime) act on the sliding slider as negative damping.

    Parameters
    ----------
    model : FrictionModel
        Any friction model.
    velocity : float
        Sliding velocity (m/s), non-zero.

    Returns
    -------
    float
        ``dF/dv`` (N s/m).
    """
    v = check.finite("velocity", velocity, "m/s")
    if v == 0.0:
        raise ValueError("velocity must be non-zero (the curve has its jump at v = 0)")
    h = 1e-3 * abs(v)
    return float((model.steady_state(v + h) - model.steady_state(v - h)) / (2 * h))


def stribeck_at_cruise() -> GMS:
    """The default stage's GMS friction with a Stribeck drop around the cruise speed.

    ``Fc = 0.5 N``, ``Fs = 1.1 N``, ``vs = 0.5 mm/s`` (the default: 0.2 N, 0.25 N,
    0.1 mm/s); pre-rolling (2 µm, 16 elements), ``C`` and ``sigma2`` as the default. At
    0.4 mm/s its slope is ``dF/dv = -1.01 kN s/m`` (:func:`friction_slope`).

    Returns
    -------
    GMS
        The friction model.
    """
    return GMS.from_presliding(
        coulomb_force=0.5,
        static_force=1.1,
        presliding_distance=2e-6,
        n_elements=16,
        stribeck_velocity=5e-4,
        viscous_coefficient=2.0,
        attraction=2e3,
    )


@dataclass(frozen=True)
class Condition:
    """One variation of the study: stage fields, PID crossover and observer gain.

    Parameters
    ----------
    label : str
        Short unique name.
    justification : str
        One line: what is varied and why it is physically plausible (or not).
    changes : mapping or tuple of (str, value) pairs
        :class:`~nanostage.stage.Stage` fields to replace (e.g. ``sensor_noise``,
        ``friction``); a value may be a function of the base stage (e.g. a delay in
        sensor samples). Stored as a tuple of pairs.
    bandwidth_hz : float, optional
        PID crossover (Hz); the study's if omitted.
    r_scale : float
        Factor on the observer's base ``R`` (both schedules), > 0; below 1 raises the
        observer bandwidth as ``r_scale**(-1/6)``.
    keep : bool
        Keep this condition's signals for the figure.
    """

    label: str
    justification: str
    changes: tuple[tuple[str, Any], ...] = ()
    bandwidth_hz: float | None = None
    r_scale: float = 1.0
    keep: bool = False

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if not isinstance(self.label, str) or not self.label:
            raise ValueError(f"label must be a non-empty string, got {self.label!r}")
        if not isinstance(self.justification, str):
            raise ValueError(f"justification must be a string, got {self.justification!r}")
        pairs = tuple(self.changes.items() if isinstance(self.changes, Mapping) else self.changes)
        names = {f.name for f in dataclasses.fields(Stage)}
        unknown = sorted(str(k) for k, _ in pairs if k not in names)
        if unknown:
            raise ValueError(f"changes: unknown Stage field(s) {', '.join(unknown)}")
        set_(self, "changes", pairs)
        if self.bandwidth_hz is not None:
            set_(self, "bandwidth_hz", check.positive("bandwidth_hz", self.bandwidth_hz, "Hz"))
        set_(self, "r_scale", check.in_range("r_scale", self.r_scale, 0.0, 1e12, low_open=True))

    def apply(self, stage: Stage) -> Stage:
        """The stage with this condition's changes.

        Parameters
        ----------
        stage : Stage
            The base stage.

        Returns
        -------
        Stage
            ``stage.replace(**changes)``.
        """
        return stage.replace(**{k: (v(stage) if callable(v) else v) for k, v in self.changes})


def one_ms_of_delay(stage: Stage) -> int:
    """Sensor samples in 1 ms of measurement delay on ``stage`` (at least one).

    Parameters
    ----------
    stage : Stage
        The base stage.

    Returns
    -------
    int
        ``round(1e-3 * sensor_rate)``.
    """
    return max(1, round(1e-3 * stage.sensor_rate))


def default_conditions() -> tuple[Condition, ...]:
    """The study's conditions: the default stage, then one candidate mechanism each.

    Returns
    -------
    tuple of Condition
        Eight conditions; the last (Stribeck friction with a 30 Hz PID) is kept for the
        figure. Numbers in the justifications are from ``docs/calibration.md``.
    """
    noise = {"sensor_noise": 30e-9}
    stribeck = {"friction": stribeck_at_cruise()}
    return (
        Condition("default", "Stage.default() with the study's PID (docs/stage.md)"),
        Condition(
            "noisy sensor",
            "30 nm interferometer noise (100x default): what 75 µs of timing jitter gives "
            "at 0.4 mm/s; noise enters the loop linearly",
            noise,
        ),
        Condition(
            "fast observer + noise",
            "R / 1e4: observer bandwidth 136 Hz instead of 29 Hz, with the 30 nm noise",
            noise,
            r_scale=1e-4,
        ),
        Condition(
            "PID 30 Hz",
            "crossover near the observer's 29 Hz; it reproduces the paper's PID NRMSE "
            "with the default friction (docs/stage.md)",
            bandwidth_hz=30.0,
        ),
        Condition(
            "ripple 28 Hz, PID 30 Hz",
            "20 mN force ripple of 14 µm period, 28 Hz at 0.4 mm/s: the frequency the "
            "constant-R observer amplifies most (worst case, not a voice-coil feature)",
            {"ripple_amplitude": 0.02, "ripple_period": 14e-6},
            bandwidth_hz=30.0,
        ),
        Condition(
            "delay 1 ms + fast observer",
            "1 ms of delay the observer does not model (25 samples at 25 kHz), with "
            "R / 1e4 (PID tuned for the delay)",
            {"measurement_delay": one_ms_of_delay},
            r_scale=1e-4,
        ),
        Condition(
            "Stribeck at cruise, PID 80 Hz",
            "friction falling at 0.4 mm/s (Fc 0.5 N, Fs 1.1 N, vs 0.5 mm/s: "
            "dF/dv = -1.0 kN s/m) with the default 80 Hz PID",
            stribeck,
        ),
        Condition(
            "Stribeck at cruise, PID 30 Hz",
            "the same friction with a 30 Hz PID: -1.0 kN s/m exceeds what the constant-R "
            "loop tolerates (0.89) but not the adaptive-R loop (1.22) or the PID (1.35)",
            stribeck,
            bandwidth_hz=30.0,
            keep=True,
        ),
    )


def cruise_move(rate: float, distance: float = DEFAULT_DISTANCE_M) -> Trajectory:
    """The paper's move profile (0.4 mm/s, jerk-limited), one way, shortened.

    Parameters
    ----------
    rate : float
        Sample rate (Hz).
    distance : float
        Move length (m), 1 mm to 0.2 m (from 0.92 mm on it cruises at ``v_max``).

    Returns
    -------
    Trajectory
        ``DWELL_S`` at rest, the move, ``DWELL_S`` at rest.
    """
    d = check.in_range("distance", distance, 1e-3, 0.2, "m")
    return point_to_point(
        d,
        paper.LINEAR_MAX_VELOCITY,
        paper.LINEAR_MAX_ACCELERATION,
        paper.LINEAR_MAX_JERK,
        rate,
        dwell=DWELL_S,
        return_trip=False,
        origin_dwell=DWELL_S,
    )


def dominant_frequency(signal: np.ndarray, rate: float) -> float:
    """Frequency of the largest peak of the Hann-windowed spectrum, DC excluded (Hz).

    Parameters
    ----------
    signal : numpy.ndarray
        Uniformly sampled signal (mean removed here).
    rate : float
        Sample rate (Hz).

    Returns
    -------
    float
        Peak frequency; NaN for fewer than 16 samples.
    """
    x = np.asarray(signal, dtype=np.float64)
    if x.size < 16:
        return math.nan
    spectrum = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(x.size)))
    spectrum[0] = 0.0
    return float(np.fft.rfftfreq(x.size, 1.0 / rate)[np.argmax(spectrum)])


@dataclass(frozen=True)
class CruiseOutcome:
    """Cruise-phase metrics of one run.

    Parameters
    ----------
    label : str
        Condition label.
    controller : str
        ``"pid"``, ``"pid+kf"`` (constant R) or ``"pid+kf-adaptive"``.
    bandwidth_hz : float
        PID crossover used (Hz).
    cruise_rms_nm : float
        RMS of the measured error ``reference - measured_position`` in the cruise (nm).
    cruise_ac_rms_nm : float
        RMS of the true error ``reference - position`` about its cruise mean (nm); the
        mean is mostly the sensor delay's lag ``v tau``, 16 nm on the default stage.
    cruise_pp_nm : float
        Peak-to-peak of the true error in the cruise (nm).
    frequency_hz : float
        Dominant frequency of the true error in the cruise (Hz).
    min_velocity_ratio : float
        Smallest true velocity in the cruise over ``v_max``; <= 0 means the slider
        stopped or reversed (stick-slip).
    nrmse_percent : float
        NRMSE of the whole move (%), the founding paper's eq. (8).
    stable : bool
        The simulator's flag (False: diverged or saturated).
    reason : str
        Why not stable.
    """

    label: str
    controller: str
    bandwidth_hz: float
    cruise_rms_nm: float
    cruise_ac_rms_nm: float
    cruise_pp_nm: float
    frequency_hz: float
    min_velocity_ratio: float
    nrmse_percent: float
    stable: bool
    reason: str = ""


def cruise_window(result: SimulationResult, reference: Trajectory) -> np.ndarray:
    """Samples of ``result`` in the cruise phase, ``|v_ref| > CRUISE_FRACTION v_max``.

    Parameters
    ----------
    result : SimulationResult
        A run of ``reference``.
    reference : Trajectory
        The reference it tracked.

    Returns
    -------
    numpy.ndarray
        Boolean mask over ``result.t``.
    """
    v_ref = reference.at(result.t)[1]
    return np.abs(v_ref) > CRUISE_FRACTION * paper.LINEAR_MAX_VELOCITY


def _measure(label, controller, bandwidth_hz, result, mask, rate) -> CruiseOutcome:
    nan = math.nan
    e_meas = (result.reference - result.measured_position)[mask]
    e_true = (result.reference - result.position)[mask]
    ok = e_true.size > 1
    return CruiseOutcome(
        label=label,
        controller=controller,
        bandwidth_hz=bandwidth_hz,
        cruise_rms_nm=float(np.sqrt(np.mean(e_meas**2))) * 1e9 if ok else nan,
        cruise_ac_rms_nm=float(np.std(e_true)) * 1e9 if ok else nan,
        cruise_pp_nm=float(np.ptp(e_true)) * 1e9 if ok else nan,
        frequency_hz=dominant_frequency(e_true, rate),
        min_velocity_ratio=float(result.velocity[mask].min()) / paper.LINEAR_MAX_VELOCITY
        if ok
        else nan,
        nrmse_percent=result.nrmse() if result.t.size > 1 else nan,
        stable=result.stable,
        reason=result.reason,
    )


def _observer(stage: Stage, controller: str, r_scale: float) -> KalmanFrictionObserver | None:
    if controller == "pid":
        return None
    base = KalmanFrictionObserver.paper(stage, adaptive=controller.endswith("adaptive"))
    return KalmanFrictionObserver(
        base.mass,
        base.force_constant,
        base.period,
        Q=base.Q,
        R=base.R * r_scale,
        r_schedule=base.r_schedule,
    )


@dataclass(frozen=True, eq=False)
class ConstantRStudy:
    """Outcome of :func:`constant_r_study`.

    Parameters
    ----------
    conditions : tuple of Condition
        The conditions run, in order.
    outcomes : tuple of CruiseOutcome
        One per condition and controller (:data:`CONTROLLERS` order).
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
        const = getattr(self.outcome(label, "pid+kf"), metric)
        return const / getattr(self.outcome(label, "pid+kf-adaptive"), metric)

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

    def plot(self, path: str | Path | None = None):
        """Draw the study (see :func:`plot_constant_r_study`).

        Parameters
        ----------
        path : str or pathlib.Path, optional
            Also save the figure there.

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        from ..report.constant_r import plot_constant_r_study

        return plot_constant_r_study(self, path)

    def save_figures(self, out_dir: str | Path) -> dict[str, Path]:
        """Write the study's figure as ``constant_r_study.png`` into ``out_dir``.

        Parameters
        ----------
        out_dir : str or pathlib.Path
            Folder (created if missing).

        Returns
        -------
        dict of str to pathlib.Path
            ``{FIGURE_NAME: path}``.
        """
        import matplotlib.pyplot as plt

        from ..report.constant_r import plot_constant_r_study

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        path = out / f"{FIGURE_NAME}.png"
        plt.close(plot_constant_r_study(self, path))
        return {FIGURE_NAME: path}

    def to_html(self) -> str:
        """The table of :meth:`rows` as a self-contained, escaped HTML fragment.

        Returns
        -------
        str
            A paragraph and a ``<table>`` (see :func:`nanostage.report.constant_r.html`).
        """
        from ..report.constant_r import study_html

        return study_html(self)


def _run_condition(job: tuple) -> tuple[list[CruiseOutcome], dict, np.ndarray]:
    """Run one condition with each controller (a job of :func:`constant_r_study`)."""
    cond, base, bw, seed, distance, keep = job
    st = cond.apply(base)
    cbw = bw if cond.bandwidth_hz is None else cond.bandwidth_hz
    try:
        pid = PID.for_stage(st, cbw)
    except ValueError as exc:
        # a condition this stage cannot be tuned for is recorded as skipped, not fatal
        nan = math.nan
        skipped = [
            CruiseOutcome(
                cond.label, c, cbw, nan, nan, nan, nan, nan, nan, False, f"skipped: {exc}"
            )
            for c in CONTROLLERS
        ]
        return skipped, {}, np.zeros(0, dtype=bool)
    ref = cruise_move(st.control_rate, distance)
    out, kept, mask = [], {}, np.zeros(0, dtype=bool)
    for controller in CONTROLLERS:
        result = simulate(st, ref, pid, _observer(st, controller, cond.r_scale), seed=seed)
        mask = cruise_window(result, ref)
        out.append(_measure(cond.label, controller, cbw, result, mask, st.control_rate))
        if keep:
            kept[controller] = result
    return out, kept, mask


def _map(func, jobs: list, workers: int | None) -> list:
    """``[func(j) for j in jobs]``, on forked workers where possible (order kept)."""
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor

    n = (os.cpu_count() or 1) if workers is None else check.integer("workers", workers, 1, 64)
    if n <= 1 or len(jobs) <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        return [func(j) for j in jobs]
    ctx = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(max_workers=min(n, len(jobs)), mp_context=ctx) as pool:
        return list(pool.map(func, jobs))


def constant_r_study(
    stage: Stage | None = None,
    *,
    conditions: Sequence[Condition] | None = None,
    bandwidth_hz: float = paper.DEFAULT_BANDWIDTH_HZ,
    seed: int = 0,
    distance: float = DEFAULT_DISTANCE_M,
    workers: int | None = None,
) -> ConstantRStudy:
    """Run each condition with the PID alone, constant R and velocity-scaled R.

    Every run tracks :func:`cruise_move` (the paper's 0.4 mm/s profile, shortened to
    ``distance``) with ``PID.for_stage(stage, bandwidth)`` and, for the observer runs,
    the paper's ``Q`` and ``R`` (times the condition's ``r_scale``) with a constant R or
    :meth:`VelocityScaledR.paper`. About 0.04 s per run for 2 mm.

    Parameters
    ----------
    stage : Stage, optional
        Base stage the conditions modify; ``Stage.default()`` if omitted.
    conditions : sequence of Condition, optional
        :func:`default_conditions` if omitted.
    bandwidth_hz : float
        PID crossover (Hz) of conditions that do not set their own.
    seed : int
        Noise seed of every run.
    distance : float
        Move length (m), see :func:`cruise_move`.
    workers : int, optional
        Processes running the conditions (forked); the CPU count if omitted.

    Returns
    -------
    ConstantRStudy
        Metrics per run; the signals of the kept condition (the first with ``keep``, else
        the one with the largest constant/adaptive cruise RMS ratio, run again).
    """
    base = Stage.default() if stage is None else stage
    if not isinstance(base, Stage):
        raise ValueError(f"stage must be a nanostage.Stage, got {type(base).__name__}")
    bw = check.positive("bandwidth_hz", bandwidth_hz, "Hz")
    seed = check.integer("seed", seed, 0, 2**32 - 1)
    conds = default_conditions() if conditions is None else tuple(conditions)
    if not conds or not all(isinstance(c, Condition) for c in conds):
        raise ValueError("conditions must be a non-empty sequence of Condition")
    labels = [c.label for c in conds]
    if len(set(labels)) != len(labels):
        raise ValueError(f"condition labels must be unique, got {labels}")
    t0 = time.perf_counter()
    telling = next((c for c in conds if c.keep), None)
    jobs = [(cond, base, bw, seed, distance, cond is telling) for cond in conds]
    outcomes: list[CruiseOutcome] = []
    kept: dict[str, SimulationResult] = {}
    kept_mask = np.zeros(0, dtype=bool)
    for out, k, mask in _map(_run_condition, jobs, workers):
        outcomes += out
        if k:
            kept, kept_mask = k, mask
    if not kept:
        # no kept condition, or it was skipped: the one with the largest ratio; NaN (a
        # run that never cruised, or a skipped condition) ranks last
        def score(c: Condition) -> float:
            const, adapt = (
                next(o for o in outcomes if o.label == c.label and o.controller == n)
                for n in CONTROLLERS[1:]
            )
            r = const.cruise_rms_nm / adapt.cruise_rms_nm
            return r if math.isfinite(r) else -math.inf

        telling = max(conds, key=score)
        _, kept, kept_mask = _run_condition((telling, base, bw, seed, distance, True))
    return ConstantRStudy(
        conditions=conds,
        outcomes=tuple(outcomes),
        telling=telling.label,
        kept=kept,
        kept_cruise=kept_mask,
        bandwidth_hz=bw,
        seed=seed,
        distance=float(distance),
        wall_time_s=time.perf_counter() - t0,
    )
