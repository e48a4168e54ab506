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
from dataclasses import dataclass, field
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

if TYPE_CHECKING:  # pragma: no cover
    from ..compensators import Compensator
    from ..control import PID
    from ..stage import Stage

#: points of the default frequency grid, log-spaced from 0.1 Hz to just below Nyquist
GRID_POINTS = 400
#: metrics of :meth:`LoopAnalysis.metrics`, in the order of ``analysis.json``
METRICS = (
    "crossover_hz",
    "gain_margin_db",
    "phase_margin_deg",
    "disk_margin",
    "peak_sensitivity",
    "peak_complementary",
)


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


def _response(system, frequency_hz: np.ndarray, period: float) -> np.ndarray:
    """``system(e^{j w T})`` at ``frequency_hz`` (complex), by python-control."""
    return np.asarray(system(np.exp(2j * np.pi * np.asarray(frequency_hz) * period)))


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


@dataclass(frozen=True, eq=False)
class LoopAnalysis:
    """Frequency responses and figures of merit of one loop.

    Parameters
    ----------
    label : str
        ``"pid"``, ``"pid+kf"``, ``"pid+kf-adaptive @ 0.4 mm/s"``, ...
    speed : float
        Speed (m/s) at which a velocity schedule is frozen (0 for a constant one).
    frequency_hz : numpy.ndarray
        The grid (Hz).
    loop_gain, sensitivity, complementary, process_sensitivity, reference_to_error :
        numpy.ndarray
        ``L``, ``S``, ``T``, ``PS`` (m/N), ``E/R`` on the grid (complex).
    crossover_hz : float
        Lowest gain crossover ``|L| = 1`` (Hz).
    gain_margin_db : float
        Upper gain margin (dB): the smallest gain factor above 1 at a phase crossover
        that destabilises the loop (``inf`` if none). Margins are 0 for a loop that is
        unstable already (``stable`` False).
    lower_gain_margin_db : float
        Lower gain margin (dB, <= 0): the largest gain factor below 1 that does
        (``-inf`` if none; a PID on a mass plant has one at low frequency).
    phase_margin_deg : float
        Smallest phase margin over the gain crossovers (degrees): the angle between
        ``L`` and -1 there, in [0, 180].
    disk_margin : float
        Balanced (skew 0) disk margin ``alpha`` of ``control.disk_margins``.
    disk_gain_margin_db, disk_phase_margin_deg : float
        The gain (dB) and phase (degrees) variations the disk guarantees together.
    peak_sensitivity, peak_complementary : float
        ``max |S|`` and ``max |T|`` up to Nyquist.
    peak_sensitivity_hz : float
        Where ``|S|`` peaks (Hz).
    stable : bool
        Whether every closed-loop pole lies inside the unit circle.
    pole_radius : float
        Largest closed-loop pole magnitude.
    observer_bandwidth_hz : float
        The compensator's bandwidth at ``speed`` (NaN for the PID alone).
    systems : LoopSystems
        The python-control systems (for responses at other frequencies).
    """

    label: str
    speed: float
    frequency_hz: np.ndarray = field(repr=False)
    loop_gain: np.ndarray = field(repr=False)
    sensitivity: np.ndarray = field(repr=False)
    complementary: np.ndarray = field(repr=False)
    process_sensitivity: np.ndarray = field(repr=False)
    reference_to_error: np.ndarray = field(repr=False)
    crossover_hz: float
    gain_margin_db: float
    lower_gain_margin_db: float
    phase_margin_deg: float
    disk_margin: float
    disk_gain_margin_db: float
    disk_phase_margin_deg: float
    peak_sensitivity: float
    peak_sensitivity_hz: float
    peak_complementary: float
    stable: bool
    pole_radius: float
    observer_bandwidth_hz: float
    systems: LoopSystems = field(repr=False)

    def response(self, name: str, frequency_hz: np.ndarray | float) -> np.ndarray:
        """One closed-loop map at any frequencies (Hz), evaluated from its system.

        Parameters
        ----------
        name : str
            ``loop_gain``, ``sensitivity``, ``complementary``, ``process_sensitivity`` or
            ``reference_to_error``.
        frequency_hz : float or array_like
            Frequencies (Hz).

        Returns
        -------
        numpy.ndarray
            Complex responses.
        """
        names = (
            "loop_gain",
            "sensitivity",
            "complementary",
            "process_sensitivity",
            "reference_to_error",
        )
        if name not in names:
            raise ValueError(f"name must be one of {', '.join(names)}, got {name!r}")
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=np.float64))
        return _response(getattr(self.systems, name), f, self.systems.loop_gain.dt)

    def force_sensitivity(self, frequency_hz: np.ndarray | float, hold: float = 0.0) -> np.ndarray:
        """Position response (m/N) at the control instants to a sinusoidal force on the
        driven body that is continuous (``hold = 0``) or held over steps of ``hold``
        seconds: ``P_h(e^{j w h}) e^{-j w D} S(e^{j w T})``.

        ``P_h`` is the force channel sampled with a hold of ``hold`` (``control.c2d``;
        the continuous ``P(j w)`` for 0), ``D`` the measurement delay. The loop acts on
        the samples, so the response of the samples is the open-loop one times ``S``
        (exact at the fundamental; Franklin, Powell & Workman 1998, ch. 4). With
        ``hold = T`` this is :attr:`process_sensitivity` (a force injected at the DAC).

        Parameters
        ----------
        frequency_hz : float or array_like
            Frequencies (Hz), below the Nyquist rate of the control period.
        hold : float
            Hold time of the force (s), >= 0: 0, or a divisor of the control period that
            also divides the measurement delay (the response of a held force between its
            hold instants is no shifted copy of the response at them).

        Returns
        -------
        numpy.ndarray
            Complex responses (m/N).
        """
        import control as ct

        f = np.atleast_1d(np.asarray(frequency_hz, dtype=np.float64))
        h = check.nonnegative("hold", hold, "s")
        plant = self.systems.force_plant
        T = self.systems.loop_gain.dt
        D = self.systems.measurement_delay
        if h > 0.0:
            for name, span in (("control period", T), ("measurement delay", D)):
                q = span / h
                if abs(q - round(q)) > 1e-9 * max(q, 1.0):
                    raise ValueError(
                        f"hold must divide the {name} ({span:g} s) or be 0, got {hold!r}"
                    )
        w = 2 * np.pi * f
        if h == 0.0:
            p = np.asarray(plant(1j * w))
        else:
            p = np.asarray(ct.c2d(plant, h, method="zoh")(np.exp(1j * w * h)))
        delay = np.exp(-1j * w * D)
        return np.reshape(p, f.shape) * delay * self.response("sensitivity", f)

    def metrics(self) -> dict[str, Any]:
        """The scalar figures of merit (JSON-ready; ``inf`` and NaN as None).

        Returns
        -------
        dict
            :data:`METRICS` first, then the others.
        """
        keys = (
            *METRICS,
            "lower_gain_margin_db",
            "disk_gain_margin_db",
            "disk_phase_margin_deg",
            "peak_sensitivity_hz",
            "stable",
            "pole_radius",
            "observer_bandwidth_hz",
            "speed",
        )
        out: dict[str, Any] = {}
        for key in keys:
            value = getattr(self, key)
            if isinstance(value, bool):
                out[key] = value
            else:
                out[key] = float(value) if math.isfinite(value) else None
        out["speed_m_s"] = out.pop("speed")
        return out

    def to_dict(self) -> dict[str, Any]:
        """:meth:`metrics` and the responses on the grid as magnitude (dB) and phase (deg).

        Returns
        -------
        dict
            JSON-ready.
        """
        out: dict[str, Any] = {"label": self.label, **self.metrics()}
        out["frequency_hz"] = self.frequency_hz.tolist()
        for name in ("loop_gain", "sensitivity", "complementary", "process_sensitivity"):
            h = getattr(self, name)
            out[name] = {
                "magnitude_db": (20 * np.log10(np.abs(h))).tolist(),
                "phase_deg": np.degrees(np.unwrap(np.angle(h))).tolist(),
            }
        return out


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
