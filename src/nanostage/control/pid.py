"""Discrete PID position controller with filtered derivative, anti-windup and a tuning rule."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .. import _validate as check
from . import _kernels

if TYPE_CHECKING:  # pragma: no cover
    from ..stage import Stage


#: the loop gain over a structural mode's resonance stays at most 1 / this (6 dB): then
#: |S| <= 2 there whatever the mode's phase (:meth:`PID.for_stage`)
MODE_GAIN_MARGIN = 2.0


@dataclass(frozen=True)
class PID:
    """PID on the position error ``e = x_ref - x_meas``, output the motor current (A).

    Continuous prototype ``C(s) = g(e) (kp + ki / s) + kd s / (1 + s / w_f)`` with
    ``w_f = 2 pi derivative_cutoff_hz``, discretised at the control period ``T``:

    - integral by backward Euler, ``I_k = I_{k-1} + ki T g(e_k) e_k``, frozen while the
      command is saturated in the direction the error pushes (conditional integration,
      the anti-windup against the current limit, Astrom & Hagglund 2006, sec. 3.5);
    - derivative by Tustin, ``D_k = ((2 tau - T) D_{k-1} + 2 kd (e_k - e_{k-1})) /
      (2 tau + T)``, ``tau = 1 / w_f``;
    - optional error-dependent gain (nonlinear PID, Su, Sun & Duan 2005):
      ``g(e) = 1 + nonlinear_gain (1 - sech(e / nonlinear_width))``, which raises the
      proportional and integral action for errors beyond ``nonlinear_width`` and leaves
      the small-signal loop (``g -> 1`` as ``e -> 0``) untouched. ``nonlinear_gain = 0``
      gives the linear PID.

    Parameters
    ----------
    kp : float
        Proportional gain (A/m), > 0.
    ki : float
        Integral gain (A/(m s)), >= 0.
    kd : float
        Derivative gain (A s/m), >= 0.
    derivative_cutoff_hz : float
        Corner of the derivative filter (Hz), > 0.
    nonlinear_gain : float
        ``alpha`` of ``g(e)``, >= 0 (0: linear).
    nonlinear_width : float
        ``e0`` of ``g(e)`` (m), > 0.
    output_limit : float
        Limit of the command (A), > 0 (``inf``: none): the output is clipped to it and the
        integral frozen beyond it (anti-windup). :meth:`for_stage` sets it to the nominal
        stage's current limit.

    References
    ----------
    .. [1] K. J. Astrom, T. Hagglund, "Advanced PID Control", ISA, 2006.
    .. [2] Y. X. Su, D. Sun, B. Y. Duan, "Design of an enhanced nonlinear PID controller",
       Mechatronics 15(8), 1005-1024, 2005.

    Examples
    --------
    >>> from nanostage.control import PID
    >>> PID(kp=1e4, ki=1e5, kd=50.0, derivative_cutoff_hz=1000.0).kp
    10000.0
    """

    kp: float
    ki: float
    kd: float
    derivative_cutoff_hz: float
    nonlinear_gain: float = 0.0
    nonlinear_width: float = 1e-6
    output_limit: float = math.inf

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "kp", check.positive("kp", self.kp, "A/m"))
        set_(self, "ki", check.nonnegative("ki", self.ki, "A/(m s)"))
        set_(self, "kd", check.nonnegative("kd", self.kd, "A s/m"))
        set_(
            self,
            "derivative_cutoff_hz",
            check.positive("derivative_cutoff_hz", self.derivative_cutoff_hz, "Hz"),
        )
        set_(self, "nonlinear_gain", check.in_range("nonlinear_gain", self.nonlinear_gain, 0, 1e3))
        set_(self, "nonlinear_width", check.positive("nonlinear_width", self.nonlinear_width, "m"))
        limit = self.output_limit
        if not (isinstance(limit, float) and limit == math.inf):  # inf: no limit
            limit = check.positive("output_limit", limit, "A")
        set_(self, "output_limit", float(limit))

    def pack(self, period: float) -> np.ndarray:
        """Parameters for the compiled step at control period ``period`` (s).

        Parameters
        ----------
        period : float
            Control period ``T`` (s), > 0.

        Returns
        -------
        numpy.ndarray
            ``[kp, ki, kd, T, tau, alpha, e0]``.
        """
        T = check.positive("period", period, "s")
        tau = 1.0 / (2.0 * math.pi * self.derivative_cutoff_hz)
        return np.array(
            [self.kp, self.ki, self.kd, T, tau, self.nonlinear_gain, self.nonlinear_width]
        )

    def frequency_response(self, frequency_hz: np.ndarray) -> np.ndarray:
        """Small-signal continuous-time ``C(j w)`` (A/m) of the prototype (``g = 1``).

        Parameters
        ----------
        frequency_hz : array_like
            Frequencies (Hz).

        Returns
        -------
        numpy.ndarray
            Complex gain.
        """
        s = 2j * np.pi * np.asarray(frequency_hz, dtype=np.float64)
        wf = 2 * np.pi * self.derivative_cutoff_hz
        return self.kp + self.ki / s + self.kd * s / (1 + s / wf)

    @classmethod
    def for_stage(
        cls,
        stage: Stage,
        bandwidth_hz: float = 80.0,
        phase_margin_deg: float = 45.0,
        integral_ratio: float = 6.0,
        **kwargs: float,
    ) -> PID:
        """Tune the PID for the stage's mass plant: crossover and phase margin as asked.

        ``stage`` is the nominal model the controller is designed on (on a real machine,
        the identified or data-sheet values), not the simulated plant.

        Loop model: ``L(s) = C(s) k_A / (m s^2) e^{-s tau_d}`` with ``tau_d`` the
        measurement delay plus half a control period (the zero-order hold). The rule
        fixes the integral corner at ``w_c / integral_ratio`` (``ki = kp w_c /
        integral_ratio``) and the derivative filter and zero symmetric about the
        crossover, ``kd = kp a / w_c`` and ``w_f = a w_c`` (``w_f`` kept below 0.45 times
        the control rate); it solves for ``a`` so that the
        phase margin at ``w_c = 2 pi bandwidth_hz`` is ``phase_margin_deg`` and then sets
        ``kp`` so that ``|L(j w_c)| = 1``. Friction is left out of the design (it is
        the disturbance the observer is for); the crossover is the "well tuned for the
        sliding regime" PID of the founding paper.

        **A stage with a structural mode** (``stage.mode``, non-collocated: the motor
        drives body 1, the interferometer sees body 2) adds the mode rule: the mode is
        gain-stabilised, i.e. the loop gain of the tuned PID on the two-mass plant,
        ``|C(j w) k_A X2/F(j w)|`` with ``X2/F`` from :meth:`Stage.force_to_position`,
        stays at most ``1 / MODE_GAIN_MARGIN = 1/2`` (6 dB) over the resonance band
        ``w_m (1 +- 4 zeta)``. Then ``|S| = 1 / |1 + L| <= 2`` there whatever the phase
        the mode brings (which past ``w_m`` is 180 degrees behind the mass line). A
        crossover the rule refuses raises a ValueError naming the mode and the highest
        crossover it allows (:meth:`max_bandwidth_hz`). With a damping ratio ``zeta``
        the resonance lifts the mass line by about ``1 / (2 zeta)``, so the crossover ends
        well below the mode: about 0.09 f_m for 2 % damping and 20 % of the mass
        (docs/analysis.md has the margins of the designed loops, checked with
        :mod:`nanostage.analysis`).

        Parameters
        ----------
        stage : Stage
            Mass, force constant, delays.
        bandwidth_hz : float
            Crossover frequency (Hz), in [:meth:`min_bandwidth_hz`,
            :meth:`max_bandwidth_hz`] (at most a tenth of the control rate).
        phase_margin_deg : float
            Phase margin (degrees), in [20, 75].
        integral_ratio : float
            ``w_c / w_i``, in [2, 100].
        **kwargs
            ``nonlinear_gain``, ``nonlinear_width`` passed to the PID.

        Returns
        -------
        PID
            The tuned controller.

        Raises
        ------
        ValueError
            If no derivative ratio reaches the phase margin (too much delay for the
            asked bandwidth: the message gives :meth:`max_bandwidth_hz`), the gains would
            underflow (below :meth:`min_bandwidth_hz`) or an argument is out of range.
        """
        from ..stage import Stage  # at call time: nanostage.stage is imported after control

        if not isinstance(stage, Stage):
            raise ValueError(f"stage must be a nanostage.Stage, got {type(stage).__name__}")
        unknown = sorted(set(kwargs) - {"nonlinear_gain", "nonlinear_width"})
        if unknown:
            raise ValueError(
                f"unknown keyword(s) {', '.join(unknown)} (allowed: nonlinear_gain, "
                "nonlinear_width)"
            )
        fc = check.in_range(
            "bandwidth_hz", bandwidth_hz, 0.0, stage.control_rate / 10, "Hz", low_open=True
        )
        pm = check.in_range("phase_margin_deg", phase_margin_deg, 20.0, 75.0)
        beta = check.in_range("integral_ratio", integral_ratio, 2.0, 100.0)
        if _reachable(stage, fc, pm, beta) and not _mode_ok(stage, fc, pm, beta):
            high = cls.max_bandwidth_hz(stage, pm, beta)
            mode = stage.mode
            raise ValueError(
                f"bandwidth_hz must be <= {high:.4g} Hz on this stage: its structural mode "
                f"at {mode.frequency:g} Hz (damping {mode.damping:g}, mass ratio "
                f"{mode.mass_ratio:g}) must stay gain-stabilised, loop gain <= "
                f"1/{MODE_GAIN_MARGIN:g} over the resonance; got {bandwidth_hz!r}"
            )
        if not _reachable(stage, fc, pm, beta):
            high = cls.max_bandwidth_hz(stage, pm, beta)
            raise ValueError(
                f"bandwidth_hz must be <= {high:.4g} Hz to reach phase_margin_deg {pm:g} "
                f"with {_loop_delay(stage) * 1e6:.0f} µs of loop delay and the derivative "
                f"filter below Nyquist on this stage, got {bandwidth_hz!r}; lower either"
            )
        kp, ki, kd, cutoff = _gains(stage, fc, pm, beta)
        if not _representable(kp, ki, kd, cutoff):
            low = cls.min_bandwidth_hz(stage, pm, beta)
            raise ValueError(
                f"bandwidth_hz must be >= {low:.3g} Hz on this stage (below it the PID "
                f"gains underflow), got {bandwidth_hz!r}"
            )
        return cls(
            kp=kp,
            ki=ki,
            kd=kd,
            derivative_cutoff_hz=cutoff,
            output_limit=stage.current_limit,
            **kwargs,
        )

    @classmethod
    def max_bandwidth_hz(
        cls, stage: Stage, phase_margin_deg: float = 45.0, integral_ratio: float = 6.0
    ) -> float:
        """Highest crossover :meth:`for_stage` can tune on ``stage`` for this margin (Hz).

        The rule needs the phase ``phase_margin_deg + w_c tau_d`` from the controller at
        the crossover, with the derivative filter below 0.45 times the control rate; the
        phase it can give falls as ``w_c`` rises. On a stage with a structural mode the
        loop gain over the resonance must also stay below ``1 / MODE_GAIN_MARGIN`` (see
        :meth:`for_stage`), which it does less as ``w_c`` rises. The limit is found by
        bisection (to 1e-12 relative), capped at a tenth of the control rate.

        Parameters
        ----------
        stage : Stage
            The nominal stage (its delays and control rate).
        phase_margin_deg : float
            Phase margin (degrees), in [20, 75].
        integral_ratio : float
            ``w_c / w_i``, in [2, 100].

        Returns
        -------
        float
            The largest reachable ``bandwidth_hz`` (535.8 Hz for
            ``Stage.default()`` at 45 degrees).

        Examples
        --------
        >>> from nanostage import PID, Stage
        >>> round(PID.max_bandwidth_hz(Stage.default()), 1)
        535.8
        """
        pm, beta = _check_design(stage, phase_margin_deg, integral_ratio)
        top = stage.control_rate / 10

        def ok(fc: float) -> bool:
            return _reachable(stage, fc, pm, beta) and _mode_ok(stage, fc, pm, beta)

        if ok(top):
            return top
        lo, hi = 0.0, top
        while hi - lo > 1e-12 * hi:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        return lo

    @classmethod
    def min_bandwidth_hz(
        cls, stage: Stage, phase_margin_deg: float = 45.0, integral_ratio: float = 6.0
    ) -> float:
        """Lowest crossover at which :meth:`for_stage`'s gains are normal floats (Hz).

        ``kp ~ m w_c^2 / k_A``, ``ki ~ w_c^3`` and ``kd ~ w_c`` underflow at very low
        crossovers (``1e-300`` Hz gives ``kp = 0``); the bound is found by bisection on
        ``log(bandwidth_hz)``. A loop tuned near it is representable, not useful: its
        slider barely moves (the ``tracking`` verdict of a run says so).

        Parameters
        ----------
        stage : Stage
            The nominal stage (mass, force constant, delays).
        phase_margin_deg : float
            Phase margin (degrees), in [20, 75].
        integral_ratio : float
            ``w_c / w_i``, in [2, 100].

        Returns
        -------
        float
            The smallest ``bandwidth_hz`` whose gains and derivative filter are finite
            normal floats.

        Examples
        --------
        >>> from nanostage import PID, Stage
        >>> PID.min_bandwidth_hz(Stage.default()) < 1e-90
        True
        """
        pm, beta = _check_design(stage, phase_margin_deg, integral_ratio)
        lo, hi = math.log(1e-320), math.log(stage.control_rate / 10)
        if not _representable(*_gains(stage, math.exp(hi), pm, beta)):
            raise ValueError(f"no bandwidth_hz gives representable gains on {stage!r}")
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if _representable(*_gains(stage, math.exp(mid), pm, beta)):
                hi = mid
            else:
                lo = mid
        return math.exp(hi)


def _check_design(stage, phase_margin_deg, integral_ratio) -> tuple[float, float]:
    from ..stage import Stage  # at call time: nanostage.stage is imported after control

    if not isinstance(stage, Stage):
        raise ValueError(f"stage must be a nanostage.Stage, got {type(stage).__name__}")
    pm = check.in_range("phase_margin_deg", phase_margin_deg, 20.0, 75.0)
    beta = check.in_range("integral_ratio", integral_ratio, 2.0, 100.0)
    return pm, beta


def _loop_delay(stage) -> float:
    """``tau_d``: the measurement delay plus half a control period (the ZOH) (s)."""
    return stage.measurement_delay / stage.sensor_rate + 0.5 * stage.control_period


def _shape(wc: float, a: float, beta: float) -> complex:
    """``C(j w_c) / kp`` of the rule's controller with derivative ratio ``a``."""
    s = 1j * wc
    return 1 + wc / beta / s + (a / wc) * s / (1 + s / (a * wc))


def _reachable(stage, fc: float, pm_deg: float, beta: float) -> bool:
    """Whether the rule reaches ``pm_deg`` at crossover ``fc`` (Hz) on ``stage``."""
    wc = 2 * math.pi * fc
    pm = math.radians(pm_deg)
    tau_d = _loop_delay(stage)
    # the derivative filter stays below 0.45 x the control rate (short of Nyquist)
    a_hi = min(200.0, 0.45 * stage.control_rate / fc)
    phi = pm + wc * tau_d  # the phase C must add at the crossover
    # phase margin = 180 deg + arg L(j w_c), arg of the double integrator -180 deg
    return phi < math.pi / 2 and np.angle(_shape(wc, a_hi, beta)) - wc * tau_d - pm >= 0


def _gains(stage, fc: float, pm_deg: float, beta: float) -> tuple[float, float, float, float]:
    """``(kp, ki, kd, derivative_cutoff_hz)`` of the rule at a reachable ``fc`` (Hz)."""
    wc = 2 * math.pi * fc
    phi = math.radians(pm_deg) + wc * _loop_delay(stage)
    # At s = j w_c the shape is c = (2a^2 + 1)/(a^2 + 1) + j (a^3/(a^2 + 1) - 1/beta),
    # so arg c = phi is the cubic a^3 - (1/beta + 2 t) a^2 - (1/beta + t) = 0 with
    # t = tan(phi); by Descartes' rule it has exactly one positive root.
    t = math.tan(phi)
    roots = np.roots([1.0, -(1.0 / beta + 2.0 * t), 0.0, -(1.0 / beta + t)])
    a = float(max(r.real for r in roots if abs(r.imag) < 1e-9 * abs(r) and r.real > 0))
    # |L(j w_c)| = 1: kp k_A |c| / (m w_c^2) = 1
    kp = stage.mass * wc**2 / (stage.force_constant * abs(_shape(wc, a, beta)))
    return kp, kp * wc / beta, kp * a / wc, a * fc


def _mode_ok(stage, fc: float, pm_deg: float, beta: float) -> bool:
    """Whether the rule's PID at ``fc`` keeps the stage's mode gain-stabilised: loop gain
    ``|C k_A X2/F|`` at most ``1 / MODE_GAIN_MARGIN`` over ``w_m (1 +- 4 zeta)``."""
    mode = getattr(stage, "mode", None)
    if mode is None:
        return True
    kp, ki, kd, cutoff = _gains(stage, fc, pm_deg, beta)
    pid = PID(kp=kp, ki=ki, kd=kd, derivative_cutoff_hz=cutoff)
    band = mode.frequency * (1.0 + 4.0 * mode.damping * np.linspace(-1.0, 1.0, 161))
    num, den = stage.force_to_position()
    s = 2j * np.pi * band
    gain = np.abs(pid.frequency_response(band) * stage.force_constant * np.polyval(num, s))
    gain /= np.abs(np.polyval(den, s))
    return bool(np.max(gain) <= 1.0 / MODE_GAIN_MARGIN)


def _representable(kp: float, ki: float, kd: float, cutoff: float) -> bool:
    """All gains, the cutoff and its time constant finite normal floats."""
    tiny = sys.float_info.min
    values = (kp, ki, kd, cutoff, 1.0 / (2.0 * math.pi * cutoff) if cutoff > 0 else 0.0)
    return all(math.isfinite(x) and x >= tiny for x in values)


def pid_init() -> np.ndarray:
    """PID state at rest: ``[I, D, e_prev] = 0``.

    Returns
    -------
    numpy.ndarray
        Zeros of the kernel's state length.
    """
    return np.zeros(_kernels.N_STATES)
