"""What the loop analysis allows the observer tuning: peak |S| and a minimum disk margin.

Without a bound the search drives the observer as fast as the simulated runs stay stable
(to 293 Hz on the rigid default stage, with Q and the R law on the edges of the search
box), well past what a control engineer would accept on a machine: a loop whose peak
``|S|`` is above 2 (6 dB) amplifies every disturbance near its crossover and has little
margin left for a model error. Each candidate is therefore analysed first
(:func:`nanostage.analysis.analyze`: the PID with the candidate observer on the NOMINAL
stage, a velocity-scaled R frozen at :data:`~nanostage.analysis.DEFAULT_SPEEDS`); one
that is unstable, has ``peak |S| > MAX_PEAK_SENSITIVITY`` or a disk margin below
``MIN_DISK_MARGIN`` is rejected without being simulated, scored the unstable penalty plus
its violation (so that Nelder-Mead is led back inside).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...analysis import analyze
from ...analysis.loop import default_grid
from ...compensators import Compensator, ObserverConfig
from ...control import PID
from ...stage import Stage

#: largest peak |S| a candidate may have (6 dB)
MAX_PEAK_SENSITIVITY = 2.0
#: smallest balanced disk margin alpha: with alpha = 0.5 the loop tolerates gain changes
#: of [0.6, 1.67] (-4.4 to +4.4 dB) together with phase changes of +-28 degrees
#: (Seiler, Packard & Gahinet 2020, eq. 13: [(1 - a/2)/(1 + a/2), (1 + a/2)/(1 - a/2)],
#: 2 atan(a/2)); every loop with peak |S| <= 2 and peak |T| <= 2 has alpha >= 0.5
MIN_DISK_MARGIN = 0.5
#: frequency points of the candidates' analysis (the full grid's 400 are not needed
#: to find a peak that is then refined)
GRID_POINTS = 300


@dataclass(frozen=True)
class Verdict:
    """The analysis of one candidate.

    Parameters
    ----------
    admissible : bool
        Inside the bounds.
    violation : float
        How far outside (0 inside): ``(peak |S| - 2) / 2 + (alpha_min - alpha) / alpha_min``
        over the worst loop, plus 1 if a loop is unstable.
    peak_sensitivity, disk_margin : float
        Worst over the candidate's loops.
    reason : str
        Why it is rejected ("" if admissible).
    """

    admissible: bool
    violation: float
    peak_sensitivity: float
    disk_margin: float
    reason: str = ""


def check_candidate(stage: Stage, bandwidth_hz: float, config: ObserverConfig) -> Verdict:
    """Analyse the PID with the candidate observer on the nominal ``stage``.

    Parameters
    ----------
    stage : Stage
        The nominal stage.
    bandwidth_hz : float
        The PID crossover (Hz).
    config : ObserverConfig
        The candidate.

    Returns
    -------
    Verdict
        Whether it lies within :data:`MAX_PEAK_SENSITIVITY` and :data:`MIN_DISK_MARGIN`.
    """
    observer = config.build(stage.mass, stage.force_constant, stage.control_period)
    return check_compensator(stage, bandwidth_hz, observer)


def check_compensator(stage: Stage, bandwidth_hz: float, compensator: Compensator) -> Verdict:
    """Analyse the PID with a candidate compensator of a linear kind on the nominal ``stage``.

    Parameters
    ----------
    stage : Stage
        The nominal stage.
    bandwidth_hz : float
        The PID crossover (Hz).
    compensator : Compensator
        The candidate; its kind must have a linear form
        (:func:`nanostage.analysis.linear_kinds`).

    Returns
    -------
    Verdict
        Whether it lies within :data:`MAX_PEAK_SENSITIVITY` and :data:`MIN_DISK_MARGIN`.
    """
    pid = PID.for_stage(stage, bandwidth_hz)
    grid = default_grid(stage.control_period, GRID_POINTS)
    try:
        loops = analyze(stage, pid, compensator, frequency_hz=grid).loops[1:]
    except ValueError as exc:  # no stationary gain (Riccati): not a usable observer
        return Verdict(False, 1.0, np.inf, 0.0, f"no stationary gain: {exc}")
    peak = max(loop.peak_sensitivity for loop in loops)
    disk = min(loop.disk_margin for loop in loops)
    unstable = [loop.label for loop in loops if not loop.stable]
    violation = max(0.0, peak - MAX_PEAK_SENSITIVITY) / MAX_PEAK_SENSITIVITY
    violation += max(0.0, MIN_DISK_MARGIN - disk) / MIN_DISK_MARGIN
    violation += 1.0 if unstable else 0.0
    reasons = []
    if unstable:
        reasons.append(f"unstable loop(s) {', '.join(unstable)}")
    if peak > MAX_PEAK_SENSITIVITY:
        reasons.append(f"peak |S| {peak:.3g} > {MAX_PEAK_SENSITIVITY:g}")
    if disk < MIN_DISK_MARGIN:
        reasons.append(f"disk margin {disk:.3g} < {MIN_DISK_MARGIN:g}")
    return Verdict(not reasons, violation, peak, disk, "; ".join(reasons))
