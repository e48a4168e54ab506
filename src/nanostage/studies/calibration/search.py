"""Calibrate a stage and its PID on the founding paper's PID-only facts.

The paper publishes neither its stage's friction nor its PID gains. What it measured with
the PID alone (:mod:`.facts`) characterises both; :func:`calibrate` fits the free
parameters (:data:`PARAMETERS`) to those facts with scipy's differential evolution and
nothing else. The observer never runs here: its results are the prediction the
calibrated stage is then tested on (``nanostage reproduce``).

Objective (sum of squared log errors, each fact weighted 1):

- ``ln(NRMSE(0.5 Hz, 2000 nm) / 8.42 %)^2`` (Fig. 4);
- ``ln(peak error of the linear move / 2000 nm)^2`` (Fig. 8);
- the mean over the amplitudes of ``ln(max / min over the frequencies)^2`` (Fig. 6,
  "relatively independent" of the frequency);
- ``ln(v_next / v)^2`` for every amplitude step along which the PID NRMSE does not fall
  (Fig. 6);
- ``(1 - lag / 2.4 deg)^2`` if the phase lag at 0.5 Hz / 2000 nm is below 2.4 deg
  (Fig. 4, "significant phase shift"), and ``(t / 0.5 s - 1)^2`` if the linear-move peak
  lies more than 0.5 s from a start or stop of the motion (Fig. 8).

The free parameters (:data:`PARAMETERS`, bounds argued in docs/calibration.md) are the
PID's crossover (as a fraction of the highest one :meth:`PID.for_stage
<nanostage.PID.for_stage>` allows on the candidate stage, see below), integral ratio and
nonlinear gain and width; the GMS friction's Coulomb
force per unit mass, pre-sliding distance, viscous coefficient per unit mass and static
over Coulomb ratio; the first structural mode's frequency and the command delay. The mass,
force constant, sensor and rates stay the default stage's.

The design rule is a constraint of the search, not a penalty: on a stage with a
structural mode :meth:`PID.for_stage <nanostage.PID.for_stage>` refuses a crossover whose
loop gain over the resonance exceeds 1/2 (about 0.09 times the mode frequency). The search
therefore draws ``bandwidth_fraction`` and :func:`build` sets the crossover to
``bandwidth_fraction * reachable_bandwidth_hz(stage, integral_ratio, nonlinear_gain)`` on
the candidate stage (its mode and delay): the rule's limit, lowered so that the nonlinear
PID's large-error gain ``1 + nonlinear_gain`` keeps the mode gain-stabilised too. Every
point of the search box is a PID the toolkit can tune, and the optimiser cannot leave
the feasible set.

To stay cheap the search runs 7 of the 12 sines (0.5 and 1.5 Hz at 1000, 2000 and
10000 nm, 1 Hz at 2000 nm) and the move shortened to 1.5 mm (it still reaches the
0.4 mm/s cruise, so its starts and stops are the paper's); :func:`calibrate` then
measures every fact on the full grid and the 10 mm move.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import Any

import numpy as np

from ...control import PID
from ...friction import GMS
from ...mode import FlexibleMode
from ...parallel import parallel_map, worker_count
from ...stage import Stage
from . import facts as fx

#: the free parameters: name, lower and upper bound, log-scaled search; reasons in
#: docs/calibration.md ("Calibration on the PID-only facts")
PARAMETERS: tuple[tuple[str, float, float, bool], ...] = (
    ("bandwidth_fraction", 0.2, 1.0, True),  # of PID.max_bandwidth_hz on the candidate
    ("integral_ratio", 2.0, 100.0, True),
    ("nonlinear_gain", 0.0, 10.0, False),
    ("nonlinear_width", 0.1e-6, 10e-6, True),
    ("coulomb_per_mass", 0.005, 0.3, True),  # N/kg
    ("presliding_distance", 0.5e-6, 30e-6, True),  # m
    ("viscous_per_mass", 0.1, 100.0, True),  # N s/(m kg)
    ("static_over_coulomb", 1.0, 3.0, False),
    ("mode_frequency", 150.0, 1000.0, True),  # Hz, FlexibleMode(damping 0.02, m2/m 0.2)
    ("command_delay", 0.0, 3.0, False),  # control periods, rounded
)
#: sines of the search: (Hz, m)
SEARCH_SINES = (
    (0.5, 1e-6), (0.5, 2e-6), (0.5, 1e-5), (1.0, 2e-6), (1.5, 1e-6), (1.5, 2e-6), (1.5, 1e-5),
)  # fmt: skip
#: linear move of the search (m)
SEARCH_DISTANCE = 1.5e-3
#: Stribeck velocity: held at the default stage's
STRIBECK_VELOCITY = 1e-4
#: phase margin of the calibrated PID (degrees): PidDesign's default
PHASE_MARGIN_DEG = 45.0


def _decode(x: Sequence[float]) -> dict[str, float]:
    out = {}
    for (name, lo, hi, log), u in zip(PARAMETERS, x, strict=True):
        value = math.exp(u) if log else u
        # exp(log(hi)) can round above hi
        out[name] = float(min(max(value, lo), hi))
    return out


def _bounds() -> list[tuple[float, float]]:
    return [(math.log(lo), math.log(hi)) if log else (lo, hi) for _, lo, hi, log in PARAMETERS]


def _resonance_gain(stage: Stage, pid: PID) -> float:
    """``max |C(j w) k_A X2/F(j w)|`` over ``w_m (1 +- 4 zeta)``, the small-signal PID."""
    mode = stage.mode
    band = mode.frequency * (1.0 + 4.0 * mode.damping * np.linspace(-1.0, 1.0, 161))
    num, den = stage.force_to_position()
    s = 2j * np.pi * band
    loop = pid.frequency_response(band) * stage.force_constant * np.polyval(num, s)
    return float(np.max(np.abs(loop / np.polyval(den, s))))


def reachable_bandwidth_hz(stage: Stage, integral_ratio: float, nonlinear_gain: float) -> float:
    """Highest crossover whose *large-error* loop keeps the mode gain-stabilised (Hz).

    :meth:`PID.max_bandwidth_hz <nanostage.PID.max_bandwidth_hz>` holds the small-signal
    PID (``g = 1``) to the rule ``|L| <= 1/2`` over the resonance; the nonlinear PID's
    gain reaches ``1 + nonlinear_gain`` for large errors, so the search holds
    ``(1 + nonlinear_gain) |L| <= 1/2`` as well (a describing-function gain within the
    rule's margin), by bisection below the rule's own limit.

    Parameters
    ----------
    stage : Stage
        Candidate stage (its mode, delays).
    integral_ratio : float
        ``w_c / w_i``.
    nonlinear_gain : float
        ``alpha`` of the error-dependent gain.

    Returns
    -------
    float
        The crossover (Hz); the rule's limit for a linear PID or a stage without a mode.
    """
    top = PID.max_bandwidth_hz(stage, PHASE_MARGIN_DEG, integral_ratio)
    if stage.mode is None or nonlinear_gain == 0.0:
        return top

    def ok(fc: float) -> bool:
        pid = PID.for_stage(stage, fc, PHASE_MARGIN_DEG, integral_ratio)
        return (1.0 + nonlinear_gain) * _resonance_gain(stage, pid) <= 0.5

    if ok(top):
        return top
    lo, hi = 0.0, top
    while hi - lo > 1e-9 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def build(values: dict[str, float], base: Stage | None = None) -> tuple[Stage, fx.PidDesign]:
    """The stage and PID design of a parameter set.

    Parameters
    ----------
    values : dict
        One value per name of :data:`PARAMETERS`.
    base : Stage, optional
        Everything not calibrated (mass, force constant, sensor, rates); the default
        stage if omitted.

    Returns
    -------
    stage : Stage
        ``base`` with the calibrated GMS friction (16 elements and ``vs = 0.1 mm/s`` as
        the default's), the first structural mode (:class:`~nanostage.FlexibleMode`,
        damping 0.02 and mass ratio 0.2, the interface's defaults) and the command delay
        (rounded to whole control periods).
    design : PidDesign
        The PID design (phase margin 45 deg), its crossover ``bandwidth_fraction`` times
        :func:`reachable_bandwidth_hz` on ``stage``.
    """
    base = Stage.default() if base is None else base
    fc = values["coulomb_per_mass"] * base.mass
    friction = GMS.from_presliding(
        coulomb_force=fc,
        static_force=values["static_over_coulomb"] * fc,
        presliding_distance=values["presliding_distance"],
        n_elements=16,
        stribeck_velocity=STRIBECK_VELOCITY,
        viscous_coefficient=values["viscous_per_mass"] * base.mass,
        attraction=2e3,
    )
    stage = base.replace(
        friction=friction,
        mode=FlexibleMode(values["mode_frequency"]),
        command_delay=round(values["command_delay"]),
    )
    reachable = reachable_bandwidth_hz(stage, values["integral_ratio"], values["nonlinear_gain"])
    design = fx.PidDesign(
        bandwidth_hz=values["bandwidth_fraction"] * reachable,
        integral_ratio=values["integral_ratio"],
        phase_margin_deg=PHASE_MARGIN_DEG,
        nonlinear_gain=values["nonlinear_gain"],
        nonlinear_width=values["nonlinear_width"],
    )
    return stage, design


def objective_terms(grid: dict, lag_deg: float, peak_nm: float, to_reversal_s: float) -> dict:
    """The objective's terms (see the module docstring) from the measured facts.

    Parameters
    ----------
    grid : dict
        ``{(f Hz, a nm): PID NRMSE %}`` (any subset of the paper's grid holding
        0.5 Hz / 2000 nm).
    lag_deg : float
        Phase lag at 0.5 Hz / 2000 nm (degrees).
    peak_nm : float
        Peak error of the linear move (nm).
    to_reversal_s : float
        Time from that peak to the nearest start or stop of the motion (s).

    Returns
    -------
    dict
        ``nrmse``, ``linear_peak``, ``flat_frequency``, ``falls_amplitude``,
        ``phase_lag``, ``at_reversal`` and ``total``; ``total`` is 1e6 for an unstable
        or non-finite run.
    """
    vals = np.array([*grid.values(), peak_nm])
    if not np.all(np.isfinite(vals)) or np.any(vals <= 0) or not math.isfinite(lag_deg):
        return {"total": 1e6}
    freqs = sorted({f for f, _ in grid})
    amps = sorted({a for _, a in grid})
    flat = []
    for a in amps:
        v = [grid[(f, a)] for f in freqs if (f, a) in grid]
        if len(v) > 1:
            flat.append(math.log(max(v) / min(v)) ** 2)
    falls = 0.0
    for f in freqs:
        v = [grid[(f, a)] for a in amps if (f, a) in grid]
        falls += sum(max(0.0, math.log(b / a_)) ** 2 for a_, b in pairwise(v))
    terms = {
        "nrmse": math.log(grid[(0.5, 2000.0)] / fx.PAPER_PID_NRMSE) ** 2,
        "linear_peak": math.log(peak_nm / fx.PAPER_PID_LINEAR_PEAK_NM) ** 2,
        "flat_frequency": float(np.mean(flat)) if flat else 0.0,
        "falls_amplitude": falls,
        "phase_lag": max(0.0, 1.0 - lag_deg / fx.MIN_PHASE_LAG_DEG) ** 2,
        "at_reversal": max(0.0, to_reversal_s / fx.REVERSAL_WINDOW_S - 1.0) ** 2,
    }
    terms["total"] = float(sum(terms.values()))
    return terms


def evaluate(x: Sequence[float], seed: int = 0) -> tuple[float, dict]:
    """Objective of one point of the search space (runs the search's 8 PID-only runs).

    Parameters
    ----------
    x : sequence of float
        Point in the search coordinates (log where :data:`PARAMETERS` says so).
    seed : int
        Noise seed.

    Returns
    -------
    total : float
        The objective.
    terms : dict
        Its terms (:func:`objective_terms`).
    """
    values = _decode(x)
    stage, design = build(values)
    grid, lag = {}, math.nan
    for f, a in SEARCH_SINES:
        r = fx.run_fact_job(("sine", stage, design, f, a, seed))
        grid[(f, a * 1e9)] = r["nrmse_percent"]
        if (f, a) == (0.5, 2e-6):
            lag = r["phase_lag_deg"]
        if not math.isfinite(r["nrmse_percent"]):
            return 1e6, {"total": 1e6}
    lin = fx.run_fact_job(("linear", stage, design, 0.0, SEARCH_DISTANCE, seed))
    terms = objective_terms(grid, lag, lin["peak_error_nm"], lin["peak_to_reversal_s"])
    return terms["total"], terms


def _objective(x) -> float:
    return evaluate(x)[0]


@dataclass(frozen=True)
class Calibration:
    """What :func:`calibrate` found.

    Parameters
    ----------
    values : dict
        Calibrated value per name of :data:`PARAMETERS`.
    objective : float
        The search objective at ``values``.
    terms : dict
        Its terms.
    facts : dict
        Every fact measured on the full grid and the 10 mm move
        (:func:`~.facts.collect_facts`).
    evaluations : int
        Objective evaluations.
    wall_time_s : float
        Wall time (s).
    """

    values: dict[str, float]
    objective: float
    terms: dict[str, float]
    facts: dict[str, Any]
    evaluations: int
    wall_time_s: float

    def stage_and_design(self) -> tuple[Stage, fx.PidDesign]:
        """The calibrated stage and PID design (:func:`build`).

        Returns
        -------
        tuple
            ``(stage, design)``.
        """
        return build(self.values)


def calibrate(
    *,
    generations: int = 6,
    population: int = 3,
    seed: int = 0,
    workers: int | None = None,
    log: Callable[[str], None] | None = print,
) -> Calibration:
    """Fit :data:`PARAMETERS` to the paper's PID-only facts (differential evolution).

    ``scipy.optimize.differential_evolution`` (Sobol initial population, deferred
    updating so each generation is evaluated in one
    :func:`~nanostage.parallel.parallel_map`, no gradient polish), then every fact is
    measured at the best point on the paper's full grid and 10 mm move.

    Parameters
    ----------
    generations : int
        ``maxiter`` of the search.
    population : int
        ``popsize`` (times the number of parameters per generation).
    seed : int
        Seed of the search and of the runs' noise.
    workers : int, optional
        Processes; the CPU count if omitted.
    log : callable, optional
        Called with a line per generation (objective, parameters); None: quiet.

    Returns
    -------
    Calibration
        Best parameters, objective and terms, the facts at the best point.
    """
    from scipy.optimize import differential_evolution

    n = worker_count(workers)
    t0 = time.perf_counter()
    count = [0]

    def mapper(fn, xs):
        xs = [np.asarray(x, dtype=float) for x in xs]
        count[0] += len(xs)
        return parallel_map(_objective, xs, workers=n)

    def report(intermediate_result) -> None:
        if log is not None:
            v = _decode(intermediate_result.x)
            crossover = build(v)[1].bandwidth_hz
            text = ", ".join(f"{k} {val:.4g}" for k, val in v.items())
            text += f" (crossover {crossover:.4g} Hz)"
            log(f"objective {intermediate_result.fun:.4g} after {count[0]} evaluations: {text}")

    res = differential_evolution(
        _objective,
        _bounds(),
        maxiter=generations,
        popsize=population,
        seed=seed,
        init="sobol",
        updating="deferred",
        workers=mapper,
        polish=False,
        tol=0.0,
        callback=report,
    )
    values = _decode(res.x)
    total, terms = evaluate(res.x, seed)
    stage, design = build(values)
    facts = fx.measure_pid_facts(stage, design, seed=seed, workers=n)
    return Calibration(
        values=values,
        objective=total,
        terms=terms,
        facts=facts,
        evaluations=count[0],
        wall_time_s=time.perf_counter() - t0,
    )
