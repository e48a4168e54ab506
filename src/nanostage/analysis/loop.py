"""The sampled closed loop of a nominal stage, a PID and a compensator, and its figures of
merit, on python-control.

The loop is the compiled loop's control period written as a block diagram
(:func:`control.interconnect`): ``e = r - y``, ``u = C(z) e + u_ff + du``, ``u_ff`` from
the compensator's linear form (inputs ``u``, ``y``), the plant of
:func:`~nanostage.analysis.plant.discrete_plant` (command delay, ZOH, measurement delay)
driven by ``u`` and by the force disturbance ``F_d`` at the driven body. From it:

- ``L``: the loop gain broken at the plant input (minus the return of a signal injected
  there), ``S = 1 / (1 + L)``, ``T = L / (1 + L)`` (``control.feedback``);
- ``PS``: the closed-loop map from ``F_d`` (held over the control period, as a force
  injected at the DAC) to the measured position, m/N;
- ``E/R``: reference to error (``= S`` for the PID alone; the observer's feedforward
  makes the two differ);
- margins by ``control.stability_margins`` and ``control.disk_margins`` (balanced disk,
  skew 0; Seiler, Packard & Gahinet 2020), peaks of ``|S|`` and ``|T|`` on a dense grid
  refined by ``scipy.optimize.minimize_scalar``, stability from the closed loop's poles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import _validate as check
from .controllers import (
    COMMAND,
    ERROR,
    FEEDFORWARD,
    MEASURED,
    PID_OUT,
    compensator_system,
    observer_bandwidth_hz,
    pid_system,
)
from .plant import FORCE, continuous_plant, discrete_plant
from .result import LoopAnalysis, _response

if TYPE_CHECKING:  # pragma: no cover
    from ..compensators import Compensator
    from ..control import PID
    from ..stage import Stage

#: points of the default frequency grid, log-spaced from 0.1 Hz to just below Nyquist
GRID_POINTS = 400


def default_grid(period: float, points: int = GRID_POINTS) -> np.ndarray:
    """Log-spaced frequencies (Hz) from 0.1 Hz to 0.999 of the Nyquist rate ``1 / (2T)``."""
    return np.logspace(-1.0, math.log10(0.999 / (2.0 * period)), points)


@dataclass(frozen=True)
class LoopSystems:
    """The python-control systems of one loop (see the module docstring).

    Parameters
    ----------
    loop_gain, sensitivity, complementary, process_sensitivity, reference_to_error :
        control.StateSpace
        ``L``, ``S``, ``T``, ``PS`` (m/N) and ``E/R``, discrete at the control period.
    closed_loop : control.StateSpace
        The whole loop, inputs ``r, F_d, du``, outputs ``e, y, u``: its poles decide
        stability.
    force_plant : control.StateSpace
        The continuous plant from ``F_d`` (N) to the sensed position (m), no delay.
    measurement_delay : float
        Age of the sample the controller reads (s).
    """

    loop_gain: Any
    sensitivity: Any
    complementary: Any
    process_sensitivity: Any
    reference_to_error: Any
    closed_loop: Any
    force_plant: Any = None
    measurement_delay: float = 0.0


def loop_systems(
    stage: Stage,
    pid: PID,
    compensator: Compensator | None = None,
    *,
    speed: float = 0.0,
    friction_stiffness: float = 0.0,
) -> LoopSystems:
    """Build the loop of ``pid`` and ``compensator`` on the nominal ``stage``.

    Parameters
    ----------
    stage : Stage
        The nominal stage (never the simulated plant).
    pid : PID
        The feedback controller.
    compensator : Compensator, optional
        Its linear form from :func:`~nanostage.analysis.controllers.compensator_system`.
    speed : float
        Steady speed (m/s) at which a velocity schedule is frozen.
    friction_stiffness : float
        Pre-sliding stiffness of the friction (N/m); 0 leaves the friction out.

    Returns
    -------
    LoopSystems
        ``L``, ``S``, ``T``, ``PS``, ``E/R`` and the closed loop.
    """
    import control as ct

    T = stage.control_period
    plant = discrete_plant(stage, friction_stiffness)
    C = pid_system(pid, T)
    blocks = [C]
    terms = [PID_OUT, "du"]
    if compensator is not None:
        if abs(compensator.period - T) > 1e-12 * T:
            raise ValueError(
                f"compensator period must equal the stage's control period ({T!r} s), "
                f"got {compensator.period!r}"
            )
        blocks.append(compensator_system(compensator, speed))
        terms.append(FEEDFORWARD)
    err = ct.summing_junction(["r", f"-{MEASURED}"], ERROR, dt=T)
    total = ct.summing_junction(terms, COMMAND, dt=T)
    parts = [plant, *blocks, err, total]
    closed = ct.interconnect(
        parts,
        inplist=["r", FORCE, "du"],
        outlist=[ERROR, MEASURED, COMMAND],
        inputs=["r", FORCE, "du"],
        outputs=[ERROR, MEASURED, COMMAND],
        dt=T,
        name="closed loop",
        check_unused=False,
    )
    # the loop opened at the plant input: the plant driven by "i_in", the controller's
    # command returned as output, L = -(u / i_in)
    open_plant = ct.ss(plant, inputs=["i_in", FORCE], outputs=[MEASURED], name="open plant")
    opened = ct.interconnect(
        [open_plant, *blocks, err, total],
        inplist=["i_in"],
        outlist=[COMMAND],
        inputs=["i_in"],
        outputs=[COMMAND],
        dt=T,
        check_unused=False,
    )
    one = ct.ss([], [], [], [[1.0]], T)
    L = -opened
    return LoopSystems(
        loop_gain=L,
        sensitivity=ct.feedback(one, L),
        complementary=ct.feedback(L, one),
        process_sensitivity=closed[1, 1],
        reference_to_error=closed[0, 0],
        closed_loop=closed,
        force_plant=continuous_plant(stage, friction_stiffness)[0, 1],
        measurement_delay=stage.measurement_delay / stage.sensor_rate,
    )


def _peak(system, frequency_hz: np.ndarray, period: float) -> tuple[float, float]:
    """``max |system|`` over the grid, refined between the grid neighbours of the
    largest point (scipy.optimize.minimize_scalar, bounded); ``(peak, frequency_hz)``."""
    from scipy.optimize import minimize_scalar

    mag = np.abs(_response(system, frequency_hz, period))
    i = int(np.argmax(mag))
    lo = frequency_hz[max(i - 1, 0)]
    hi = frequency_hz[min(i + 1, frequency_hz.size - 1)]
    if hi <= lo:
        return float(mag[i]), float(frequency_hz[i])
    res = minimize_scalar(
        lambda f: -abs(complex(_response(system, np.array([f]), period)[0])),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-7 * hi},
    )
    if -res.fun > mag[i]:
        return float(-res.fun), float(res.x)
    return float(mag[i]), float(frequency_hz[i])


def _stability(closed_loop) -> tuple[bool, float]:
    """Stable (every pole inside the unit circle; the observer's dF/dt random walk, within
    1e-6 of z = 1, may sit on it to 1e-9) and the largest pole radius."""
    import control as ct

    poles = np.asarray(ct.poles(closed_loop))
    radius = float(np.max(np.abs(poles))) if poles.size else 0.0
    walk = np.abs(poles - 1.0) <= 1e-6
    ok = bool(np.all(np.abs(poles[~walk]) < 1.0) and np.all(np.abs(poles[walk]) <= 1.0 + 1e-9))
    return ok, radius


def analyze_loop(
    stage: Stage,
    pid: PID,
    compensator: Compensator | None = None,
    *,
    label: str | None = None,
    speed: float = 0.0,
    frequency_hz: np.ndarray | None = None,
    friction_stiffness: float = 0.0,
) -> LoopAnalysis:
    """Responses, margins and peaks of one loop on the nominal ``stage``.

    Parameters
    ----------
    stage : Stage
        The nominal stage.
    pid : PID
        The feedback controller.
    compensator : Compensator, optional
        The compensator (its linear form, :func:`compensator_system`); PID alone if
        omitted.
    label : str, optional
        Name of the loop; ``"pid"`` or ``"pid+<kind>"`` if omitted.
    speed : float
        Speed (m/s) at which a velocity-scaled R is frozen, >= 0.
    frequency_hz : array_like, optional
        The grid (Hz), increasing, below Nyquist; :func:`default_grid` if omitted.
    friction_stiffness : float
        Pre-sliding stiffness of the friction (N/m); 0 leaves the friction out.

    Returns
    -------
    LoopAnalysis
        The loop's responses and figures of merit.

    Examples
    --------
    >>> from nanostage import PID, Stage
    >>> from nanostage.analysis import analyze_loop
    >>> stage = Stage.default()
    >>> loop = analyze_loop(stage, PID.for_stage(stage, 80.0))
    >>> round(loop.crossover_hz), round(loop.phase_margin_deg)
    (80, 45)
    """
    import warnings

    import control as ct

    T = stage.control_period
    speed = check.nonnegative("speed", speed, "m/s")
    if frequency_hz is None:
        f = default_grid(T)
    else:
        f = check.array_1d("frequency_hz", frequency_hz, min_length=2)
        if not (np.all(np.diff(f) > 0) and f[0] > 0 and f[-1] < 0.5 / T):
            raise ValueError(
                f"frequency_hz must increase within (0, {0.5 / T:g}) Hz (Nyquist), got "
                f"[{f[0]:g} .. {f[-1]:g}]"
            )
    systems = loop_systems(
        stage, pid, compensator, speed=speed, friction_stiffness=friction_stiffness
    )
    w = 2 * np.pi * f
    L = _response(systems.loop_gain, f, T)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, _, wgc, _ = ct.stability_margins(ct.frd(L, w), returnall=True)
    gm = np.atleast_1d(np.asarray(gm, dtype=float))
    pm = np.atleast_1d(np.asarray(pm, dtype=float))
    wgc = np.atleast_1d(np.asarray(wgc, dtype=float))
    upper = gm[gm > 1.0]
    lower = gm[(gm < 1.0) & (gm > 0.0)]
    # the angle between L and -1 at each crossover, whichever way round (a mode's
    # crossing 325 degrees behind is 35 degrees from -1... the other way: 145)
    pm = np.abs((pm + 180.0) % 360.0 - 180.0)
    dm, dgm, dpm = ct.disk_margins(systems.loop_gain, w, skew=0.0)
    peak_s, peak_s_hz = _peak(systems.sensitivity, f, T)
    peak_t, _ = _peak(systems.complementary, f, T)
    stable, radius = _stability(systems.closed_loop)
    if not stable:
        # margins measure the distance to instability of a stable loop: none here
        upper, lower, pm = np.ones(1), np.zeros(0), np.zeros(1)
        dm, dgm, dpm = 0.0, 0.0, 0.0
    if label is None:
        label = "pid" if compensator is None else f"pid+{compensator.kind}"
    return LoopAnalysis(
        label=label,
        speed=speed,
        frequency_hz=f,
        loop_gain=L,
        # S and T of the same L on the grid (their systems give the same values)
        sensitivity=1.0 / (1.0 + L),
        complementary=L / (1.0 + L),
        process_sensitivity=_response(systems.process_sensitivity, f, T),
        reference_to_error=_response(systems.reference_to_error, f, T),
        crossover_hz=float(wgc.min() / (2 * np.pi)) if wgc.size else math.nan,
        gain_margin_db=float(20 * np.log10(upper.min())) if upper.size else math.inf,
        lower_gain_margin_db=float(20 * np.log10(lower.max())) if lower.size else -math.inf,
        phase_margin_deg=float(pm.min()) if pm.size else math.inf,
        disk_margin=float(dm),
        disk_gain_margin_db=float(dgm),
        disk_phase_margin_deg=float(dpm),
        peak_sensitivity=peak_s,
        peak_sensitivity_hz=peak_s_hz,
        peak_complementary=peak_t,
        stable=stable,
        pole_radius=radius,
        observer_bandwidth_hz=math.nan
        if compensator is None
        else observer_bandwidth_hz(compensator, speed),
        systems=systems,
    )
