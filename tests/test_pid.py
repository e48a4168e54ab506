"""Discrete PID controller (``nanostage.control``): kernel, frequency response, tuning rule.

Independent references used below:

* the discrete equations documented in :class:`nanostage.PID`, written out again in plain
  Python (``TwinPID``, the kernel's obvious twin): backward-Euler integral
  ``I_k = I_{k-1} + ki T g(e_k) e_k``, Tustin filtered derivative
  ``D_k = ((2 tau - T) D_{k-1} + 2 kd (e_k - e_{k-1})) / (2 tau + T)``, conditional
  integration against the current limit (K. J. Astrom, T. Hagglund, "Advanced PID
  Control", ISA 2006, sec. 3.5) and ``g(e) = 1 + alpha (1 - sech(e / e0))`` (Y. X. Su,
  D. Sun, B. Y. Duan, Mechatronics 15(8), 2005);
* ``scipy.signal.cont2discrete``: ``'backward_diff'`` of ``ki / s``, ``'bilinear'`` of
  ``kd s / (1 + tau s)`` and ``'zoh'`` of the double integrator ``k_A / (m s^2)``;
* the sampled-data loop ``C(z) P_zoh(z) exp(-j w tau_m)`` evaluated on a dense grid, with
  the crossover found by ``brentq`` (and, for the closed-loop poles, the exact fractional
  measurement delay by the modified z-transform built from two ``'zoh'`` discretisations).

No closed-loop simulation of ``nanostage.simulate`` is run here: the anti-windup test
closes the loop around an exact ZOH double integrator written in this file.

Agreement reached: kernel vs twin max |du| / u_max = 2.2e-16, states 1.5e-14 relative
(0 for the linear PID); kernel frequency response vs scipy 2.9e-12 relative; tuning rule
vs the discrete loop at 80 Hz / 45 deg: crossover 80.12 Hz (+0.15 %), phase margin
44.90 deg (-0.10 deg), with either delay model; over 20-300 Hz, 20-75 deg and
integral_ratio 3-20: crossover within +1.8 %, phase margin within -0.8 deg (worst at
300 Hz, 20-30 deg, integral_ratio 3: the rule neglects the backward-Euler integral's
phase lead w T / 2, which raises |C| by about (w T / 2) / integral_ratio).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal as sig
from scipy.optimize import brentq

from nanostage import PID, Stage
from nanostage.control import _kernels, pid_init
from nanostage.friction import Coulomb

U_MAX = 2.0  # A, the default stage's current limit


def make_stage() -> Stage:
    """``Stage.default()``; if its friction model cannot be built, the same stage on Coulomb.

    Only mass, force constant, rates, delay and current limit matter here.
    """
    try:
        return Stage.default()
    except Exception:  # the GMS model may be unfinished; its fields are not used here
        return Stage(
            mass=10.0,
            force_constant=10.0,
            friction=Coulomb(coulomb_force=0.2),
            current_limit=2.0,
            sensor_rate=25_000.0,
            control_rate=6_250.0,
            measurement_delay=1,
        )


@pytest.fixture(scope="module")
def stage() -> Stage:
    return make_stage()


# -- the obvious twin -------------------------------------------------------------------


def sech(x: float) -> float:
    """``1 / cosh(x)`` written overflow-free as ``2 exp(-|x|) / (1 + exp(-2 |x|))``."""
    t = math.exp(-abs(x))
    return 2.0 * t / (1.0 + t * t)


class TwinPID:
    """Plain-Python PID from the documented equations, built from the public fields.

    ``anti_windup=False`` integrates always (the PID without anti-windup).
    """

    def __init__(self, pid: PID, period: float, anti_windup: bool = True) -> None:
        self.kp, self.ki, self.kd = pid.kp, pid.ki, pid.kd
        self.T = period
        self.tau = 1.0 / (2.0 * math.pi * pid.derivative_cutoff_hz)
        self.alpha, self.e0 = pid.nonlinear_gain, pid.nonlinear_width
        self.anti_windup = anti_windup
        self.I = 0.0
        self.D = 0.0
        self.e_prev = 0.0
        self.frozen = False

    def gain(self, e: float) -> float:
        # g(e) = 1 + alpha (1 - sech(e / e0))
        return 1.0 + self.alpha * (1.0 - sech(e / self.e0))

    def step(self, e: float, u_ff: float, u_max: float) -> float:
        g = self.gain(e)
        T, tau = self.T, self.tau
        # D_k = ((2 tau - T) D_{k-1} + 2 kd (e_k - e_{k-1})) / (2 tau + T)
        D = ((2.0 * tau - T) * self.D + 2.0 * self.kd * (e - self.e_prev)) / (2.0 * tau + T)
        # I_k = I_{k-1} + ki T g(e_k) e_k
        I_new = self.I + self.ki * T * g * e
        v = self.kp * g * e + I_new + D + u_ff
        # conditional integration: no integration while the command is saturated in the
        # direction the error pushes it
        pushes_out = (v > u_max and e > 0.0) or (v < -u_max and e < 0.0)
        self.frozen = self.anti_windup and pushes_out
        if self.frozen:
            I_new = self.I
        self.I, self.D, self.e_prev = I_new, D, e
        return min(max(v, -u_max), u_max)

    def state(self) -> np.ndarray:
        return np.array([self.I, self.D, self.e_prev])


def random_errors_with_saturation(n: int, seed: int, kp: float) -> tuple[np.ndarray, np.ndarray]:
    """A noisy error with held episodes of +-(1.5..4) u_max / kp, and a feed-forward."""
    rng = np.random.default_rng(seed)
    e = 0.05 * U_MAX / kp * rng.standard_normal(n)
    k = 0
    while k < n:
        k += int(rng.integers(50, 300))
        length = int(rng.integers(20, 200))
        level = rng.choice([-1.0, 1.0]) * rng.uniform(1.5, 4.0) * U_MAX / kp
        e[k : k + length] += level
        k += length
    u_ff = 0.3 * U_MAX * np.sin(np.arange(n) / 97.0)
    return e, u_ff


# -- 1. kernel vs twin ------------------------------------------------------------------


@pytest.mark.kernel
@pytest.mark.parametrize("alpha", [0.0, 3.0])
def test_kernel_matches_plain_python_twin_over_saturation_episodes(stage, alpha):
    T = stage.control_period
    pid = PID.for_stage(stage, 80.0, 45.0, nonlinear_gain=alpha, nonlinear_width=2e-6)
    e, u_ff = random_errors_with_saturation(3000, seed=7, kp=pid.kp)
    p = pid.pack(T)
    s = pid_init()
    twin = TwinPID(pid, T)
    du = ds = 0.0
    n_high = n_low = n_frozen = n_integrating_while_saturated = 0
    for k in range(e.size):
        u = _kernels.pid_step(p, s, e[k], u_ff[k], U_MAX)
        u_ref = twin.step(e[k], u_ff[k], U_MAX)
        du = max(du, abs(u - u_ref) / U_MAX)
        ref_state = twin.state()
        ds = max(ds, float(np.max(np.abs(s - ref_state) / (np.abs(ref_state) + 1e-300))))
        assert abs(u) <= U_MAX
        n_high += u_ref == U_MAX
        n_low += u_ref == -U_MAX
        n_frozen += twin.frozen
        n_integrating_while_saturated += abs(u_ref) == U_MAX and not twin.frozen
    # the sequence exercises every branch of the saturation logic
    assert min(n_high, n_low) > 100
    assert n_frozen > 100 and n_integrating_while_saturated > 10
    # measured: du <= 2.2e-16, ds <= 1.5e-14 (alpha > 0: sech by another formula; states
    # near zero make the relative figure large), both 0 for alpha = 0
    assert du <= 1e-12
    assert ds <= 1e-12


@pytest.mark.kernel
def test_pack_layout_and_initial_state():
    pid = PID(
        kp=2.0, ki=3.0, kd=5.0, derivative_cutoff_hz=7.0, nonlinear_gain=11.0, nonlinear_width=13.0
    )
    p = pid.pack(1e-3)
    assert p.dtype == np.float64 and p.size == _kernels.N_PARAMS
    assert p[_kernels.KP] == 2.0 and p[_kernels.KI] == 3.0 and p[_kernels.KD] == 5.0
    assert p[_kernels.T] == 1e-3
    # tau = 1 / w_f, w_f = 2 pi derivative_cutoff_hz
    assert p[_kernels.TAU] == pytest.approx(1.0 / (2.0 * math.pi * 7.0), rel=1e-15)
    assert p[_kernels.ALPHA] == 11.0 and p[_kernels.E0] == 13.0
    s = pid_init()
    assert s.shape == (_kernels.N_STATES,) and not s.any()


# -- 2. frequency response vs scipy discretisations -------------------------------------


def scipy_controller_tf(pid: PID, T: float) -> tuple[np.ndarray, np.ndarray]:
    """``kp + BE{ki / s} + Tustin{kd s / (1 + tau s)}`` as one ratio of z-polynomials."""
    tau = 1.0 / (2.0 * math.pi * pid.derivative_cutoff_hz)
    ni, di, _ = sig.cont2discrete(([pid.ki], [1.0, 0.0]), T, method="backward_diff")
    nd, dd, _ = sig.cont2discrete(([pid.kd, 0.0], [tau, 1.0]), T, method="bilinear")
    ni, nd = np.ravel(ni), np.ravel(nd)
    den = np.polymul(di, dd)
    num = np.polyadd(np.polyadd(pid.kp * den, np.polymul(ni, dd)), np.polymul(nd, di))
    return num, den


def kernel_frequency_response(pid: PID, T: float, n: int) -> np.ndarray:
    """``C(e^{j w T})`` at the DFT bins from the kernel's impulse response.

    The integrator's impulse response does not decay, so the FFT is taken of its first
    difference, ``(1 - z^-1) C(z)``, whose impulse response does, and divided back.
    """
    p = pid.pack(T)
    s = pid_init()
    eps = 1e-9  # m, small: linear, far from the current limit
    h = np.empty(n)
    for k in range(n):
        h[k] = _kernels.pid_step(p, s, eps if k == 0 else 0.0, 0.0, 1e30) / eps
    dh = np.diff(h, prepend=0.0)
    w = 2.0 * np.pi * np.fft.rfftfreq(n)  # rad/sample
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.fft.rfft(dh) / (1.0 - np.exp(-1j * w))


@pytest.mark.kernel
@pytest.mark.parametrize("cutoff_hz", [300.0, 2500.0, 5000.0])
def test_kernel_frequency_response_matches_scipy_discretisations(cutoff_hz):
    # 5 kHz is above the Nyquist rate (2 tau < T: negative real derivative pole)
    T = 1.0 / 6250.0
    n = 6250  # 1 Hz bins
    pid = PID(kp=9e4, ki=7.5e6, kd=4.7e2, derivative_cutoff_hz=cutoff_hz)
    H = kernel_frequency_response(pid, T, n)
    freqs = np.array([1, 10, 80, 300, 1000, 2500, 3124])
    num, den = scipy_controller_tf(pid, T)
    _, H_ref = sig.dfreqresp(sig.dlti(num, den, dt=T), 2 * np.pi * freqs * T)
    err = np.abs(H[freqs] - H_ref) / np.abs(H_ref)
    # measured: <= 2.9e-12 (FFT round-off of 6250 samples, division by 1 - e^-jw)
    assert np.max(err) < 1e-10, err


@pytest.mark.kernel
def test_discrete_response_tends_to_the_continuous_prototype():
    # backward Euler and Tustin are first- and second-order accurate: at w T << 1 the
    # discrete C differs from PID.frequency_response by O(w T) relatively
    T = 1.0 / 6250.0
    pid = PID(kp=9e4, ki=7.5e6, kd=4.7e2, derivative_cutoff_hz=300.0)
    H = kernel_frequency_response(pid, T, 6250)
    for f in (1, 5, 20):
        wT = 2 * np.pi * f * T
        c = pid.frequency_response(np.array([float(f)]))[0]
        assert abs(H[f] / c - 1.0) < wT


# -- 3. tuning rule vs the sampled-data loop --------------------------------------------


def zoh_plant_tf(stage: Stage) -> tuple[np.ndarray, np.ndarray]:
    """``k_A / (m s^2)`` behind a zero-order hold at the control period (scipy 'zoh')."""
    num, den, _ = sig.cont2discrete(
        ([stage.force_constant / stage.mass], [1.0, 0.0, 0.0]), stage.control_period, "zoh"
    )
    return np.ravel(num), np.ravel(den)


def delayed_plant_tf(stage: Stage) -> tuple[np.ndarray, np.ndarray]:
    """ZOH double integrator sampled ``tau_m`` late, exactly (modified z-transform).

    With ``tau_m = n T + f`` (``0 <= f < T``), the sample at ``k T`` is the position at
    ``(k - n - 1) T + (T - f)``: ``y_k = z^-(n+1) [C A_s (zI - A)^-1 B + C B_s] u_k``,
    where ``(A, B)`` and ``(A_s, B_s)`` are the 'zoh' discretisations over ``T`` and
    ``T - f``. For ``f = 0`` it is ``z^-n`` times the plain ZOH plant.
    """
    b = stage.force_constant / stage.mass
    T = stage.control_period
    n_whole, rem = divmod(stage.measurement_delay, stage.samples_per_control)
    frac = rem / stage.sensor_rate
    Ac, Bc = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [b]])
    Cc, Dc = np.array([[1.0, 0.0]]), np.array([[0.0]])
    A, B, *_ = sig.cont2discrete((Ac, Bc, Cc, Dc), T, method="zoh")
    if frac == 0.0:
        num, den = sig.ss2tf(A, B, Cc, Dc)
        extra = n_whole
    else:
        As, Bs, *_ = sig.cont2discrete((Ac, Bc, Cc, Dc), T - frac, method="zoh")
        num, den = sig.ss2tf(A, B, Cc @ As, Cc @ Bs)
        extra = n_whole + 1
    return np.ravel(num), np.polymul(den, np.r_[1.0, np.zeros(extra)])


def loop_gain(stage: Stage, pid: PID, delay_model: str):
    """``f -> L(e^{j 2 pi f T})`` of the discrete loop, broken at the controller output."""
    T = stage.control_period
    nc, dc = scipy_controller_tf(pid, T)
    tau_m = stage.measurement_delay / stage.sensor_rate
    if delay_model == "exp":
        npl, dpl = zoh_plant_tf(stage)
    else:
        npl, dpl = delayed_plant_tf(stage)

    def L(f):
        z = np.exp(2j * np.pi * np.asarray(f) * T)
        out = np.polyval(nc, z) / np.polyval(dc, z) * np.polyval(npl, z) / np.polyval(dpl, z)
        if delay_model == "exp":
            out = out * np.exp(-2j * np.pi * np.asarray(f) * tau_m)
        return out

    return L


def crossover_and_margin(stage: Stage, pid: PID, delay_model: str) -> tuple[float, float]:
    """The (single) gain crossover below Nyquist and the phase margin there (deg)."""
    L = loop_gain(stage, pid, delay_model)
    f = np.geomspace(0.1, 0.4999 * stage.control_rate, 40_000)
    above = np.abs(L(f)) >= 1.0
    changes = np.flatnonzero(above[1:] != above[:-1])
    assert changes.size == 1, f"{changes.size} gain crossovers"
    i = changes[0]
    fc = brentq(lambda x: math.log(abs(L(x))), f[i], f[i + 1], xtol=1e-12)
    pm = (180.0 + math.degrees(np.angle(L(fc)))) % 360.0
    return fc, pm


def reachable(stage: Stage, bandwidth_hz: float, phase_margin_deg: float, beta: float = 6.0):
    """Whether the documented rule can reach the margin: the lead of C/kp with the
    derivative filter at its cap, 0.45 x the control rate, minus the delay phase."""
    wc = 2 * math.pi * bandwidth_hz
    a = min(200.0, 0.45 * stage.control_rate / bandwidth_hz)
    s = 1j * wc
    lead = np.angle(1 + wc / beta / s + (a / wc) * s / (1 + s / (a * wc)))
    tau_d = stage.measurement_delay / stage.sensor_rate + 0.5 * stage.control_period
    return math.degrees(lead - wc * tau_d) >= phase_margin_deg


@pytest.mark.parametrize("delay_model", ["exp", "modified_z"])
def test_tuning_rule_meets_crossover_and_margin_at_80_hz(stage, delay_model):
    pid = PID.for_stage(stage, 80.0, 45.0, 6.0)
    fc, pm = crossover_and_margin(stage, pid, delay_model)
    # measured: fc = 80.12 Hz (+0.15 %), pm = 44.90 deg (-0.10 deg), both delay models
    assert fc == pytest.approx(80.0, rel=0.02)
    assert pm == pytest.approx(45.0, abs=2.0)
    # integral corner at the documented w_c / integral_ratio
    assert pid.ki / pid.kp == pytest.approx(2 * math.pi * 80.0 / 6.0, rel=1e-12)


@pytest.mark.parametrize("bandwidth_hz", [20.0, 50.0, 150.0, 300.0])
@pytest.mark.parametrize("phase_margin_deg", [20.0, 30.0, 60.0, 75.0])
@pytest.mark.parametrize("integral_ratio", [3.0, 20.0])
def test_tuning_rule_over_bandwidths_and_margins(
    stage, bandwidth_hz, phase_margin_deg, integral_ratio
):
    # the rule models the ZOH as T/2 of delay and designs in continuous time; the
    # discrete loop sees the ZOH's sinc magnitude and the BE/Tustin warping, small
    # below control_rate / 20 (measured worst: +1.8 % and -0.8 deg at 300 Hz, 20-30 deg,
    # integral_ratio 3; the backward-Euler integral's lead w T / 2 dominates)
    if not reachable(stage, bandwidth_hz, phase_margin_deg, integral_ratio):
        with pytest.raises(ValueError, match="phase_margin_deg"):
            PID.for_stage(stage, bandwidth_hz, phase_margin_deg, integral_ratio)
        return
    pid = PID.for_stage(stage, bandwidth_hz, phase_margin_deg, integral_ratio)
    for delay_model in ("exp", "modified_z"):
        fc, pm = crossover_and_margin(stage, pid, delay_model)
        assert fc == pytest.approx(bandwidth_hz, rel=0.02), delay_model
        assert pm == pytest.approx(phase_margin_deg, abs=2.0), delay_model


def closed_loop_poles(stage: Stage, pid: PID) -> np.ndarray:
    """Roots of ``den_C den_P + num_C num_P`` with the exact (modified-z) delayed plant."""
    nc, dc = scipy_controller_tf(pid, stage.control_period)
    npl, dpl = delayed_plant_tf(stage)
    return np.roots(np.polyadd(np.polymul(dc, dpl), np.polymul(nc, npl)))


@pytest.mark.parametrize("measurement_delay", [0, 1, 3, 4])
def test_tuned_loops_are_stable(stage, measurement_delay):
    st = stage.replace(measurement_delay=measurement_delay)
    for bandwidth_hz in (20.0, 50.0, 80.0, 150.0, 300.0):
        for phase_margin_deg in (20.0, 30.0, 45.0, 60.0, 75.0):
            try:
                pid = PID.for_stage(st, bandwidth_hz, phase_margin_deg)
            except ValueError:
                # only allowed where the rule cannot reach the margin (derivative filter
                # capped below Nyquist; here: 300 Hz at 75 deg)
                assert not reachable(st, bandwidth_hz, phase_margin_deg)
                continue
            radius = float(np.max(np.abs(closed_loop_poles(st, pid))))
            # measured worst: 0.9989 (20 Hz, 75 deg: the slow integral pole near z = 1)
            assert radius < 1.0, (bandwidth_hz, phase_margin_deg, radius)


def test_unstable_gain_is_detected_by_the_pole_check(stage):
    # the pole check is not vacuous: 20x the tuned gain destabilises the delayed loop
    # (measured: 10x gives radius 0.985, 20x gives 1.038)
    pid = PID.for_stage(stage, 80.0, 45.0)
    hot = PID(
        kp=20 * pid.kp,
        ki=20 * pid.ki,
        kd=20 * pid.kd,
        derivative_cutoff_hz=pid.derivative_cutoff_hz,
    )
    assert np.max(np.abs(closed_loop_poles(stage, hot))) > 1.0


def test_unreachable_margin_raises_naming_phase_margin(stage):
    slow = stage.replace(measurement_delay=5)  # 200 µs
    tau_d = 5 / slow.sensor_rate + 0.5 * slow.control_period
    # the delay alone eats more than 90 - 75 deg at 600 Hz
    assert math.degrees(2 * math.pi * 600.0 * tau_d) > 15.0
    with pytest.raises(ValueError, match="phase_margin_deg"):
        PID.for_stage(slow, 600.0, 75.0)


# -- 4. anti-windup ---------------------------------------------------------------------


@pytest.mark.kernel
def test_integral_frozen_while_saturated_in_the_error_direction():
    T = 1.0 / 6250.0
    pid = PID(kp=1e4, ki=1e6, kd=0.0, derivative_cutoff_hz=1000.0)
    p = pid.pack(T)
    s = pid_init()
    e_big = 10 * U_MAX / pid.kp  # kp e alone is 10 u_max
    integrals = []
    for _ in range(50):
        assert _kernels.pid_step(p, s, e_big, 0.0, U_MAX) == U_MAX
        integrals.append(s[_kernels.INTEGRAL])
    assert integrals == [0.0] * 50
    twin = TwinPID(pid, T, anti_windup=False)
    for _ in range(50):
        twin.step(e_big, 0.0, U_MAX)
    # without anti-windup the integral grows by ki T e per period
    assert twin.I == pytest.approx(50 * pid.ki * T * e_big, rel=1e-12)
    # saturated high but the error now pulls down: the integral moves at once
    e_neg = -0.5 * e_big
    for _ in range(3):
        assert _kernels.pid_step(p, s, e_neg, 10 * U_MAX, U_MAX) == U_MAX  # u_ff holds u high
    assert s[_kernels.INTEGRAL] == pytest.approx(3 * pid.ki * T * e_neg, rel=1e-12)
    # mirror image
    s = pid_init()
    for _ in range(20):
        assert _kernels.pid_step(p, s, -e_big, 0.0, U_MAX) == -U_MAX
    assert s[_kernels.INTEGRAL] == 0.0


def step_response(stage: Stage, pid: PID, step: float, n: int, anti_windup: bool):
    """Step of ``step`` metres on the exact ZOH double integrator, current limited.

    ``x_{k+1} = x_k + T v_k + b T^2 u_k / 2``, ``v_{k+1} = v_k + b T u_k``, ``b = k_A / m``
    (no delay, no friction). The kernel is the anti-windup controller; the twin with
    anti-windup disabled the other one.
    """
    T = stage.control_period
    b = stage.force_constant / stage.mass
    u_max = stage.current_limit
    p = pid.pack(T)
    s = pid_init()
    twin = TwinPID(pid, T, anti_windup=False)
    x = v = 0.0
    xs, integ, us, es = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        e = step - x
        if anti_windup:
            u = _kernels.pid_step(p, s, e, 0.0, u_max)
            integ[k] = s[_kernels.INTEGRAL]
        else:
            u = twin.step(e, 0.0, u_max)
            integ[k] = twin.I
        x, v = x + T * v + 0.5 * b * T * T * u, v + b * T * u
        xs[k], us[k], es[k] = x, u, e
    return xs, integ, us, es


@pytest.mark.kernel
def test_anti_windup_recovers_without_the_overshoot_of_a_plain_pid(stage):
    pid = PID.for_stage(stage, 80.0, 45.0)
    n = 2000  # 0.32 s
    # the linear loop's overshoot (step far below saturation) is scale-free
    x_lin, *_ = step_response(stage, pid, 1e-8, n, anti_windup=True)
    overshoot_linear = x_lin.max() / 1e-8 - 1.0
    step = 1e-4  # kp e = 9 A: saturated for the first ~10 ms
    x_aw, i_aw, u_aw, e_aw = step_response(stage, pid, step, n, anti_windup=True)
    x_no, *_ = step_response(stage, pid, step, n, anti_windup=False)
    overshoot_aw = x_aw.max() / step - 1.0
    overshoot_no = x_no.max() / step - 1.0
    # the step does saturate, and while saturated in the error's direction the integral
    # does not move
    pushing = ((u_aw == stage.current_limit) & (e_aw > 0)) | (
        (u_aw == -stage.current_limit) & (e_aw < 0)
    )
    assert pushing.sum() > 20
    idx = np.flatnonzero(pushing)
    assert np.all(i_aw[idx] == np.r_[0.0, i_aw][idx])
    # measured: linear 36 %, anti-windup 14 %, without anti-windup 54 %
    assert overshoot_aw <= overshoot_linear < overshoot_no
    assert abs(x_aw[-1] / step - 1.0) < 1e-6


# -- 5. nonlinear gain ------------------------------------------------------------------


@pytest.mark.kernel
def test_gain_factor_limits_and_symmetry():
    alpha, e0 = 4.0, 2e-6
    pid = PID(
        kp=1.0, ki=0.0, kd=0.0, derivative_cutoff_hz=1.0, nonlinear_gain=alpha, nonlinear_width=e0
    )
    p = pid.pack(1e-4)
    assert _kernels.gain_factor(p, 0.0) == 1.0
    # sech x = 1 - x^2/2 + 5 x^4/24 - ...: g - 1 = alpha x^2 / 2 (1 - 5 x^2 / 12 + ...)
    for x in (1e-2, 1e-3):
        g = _kernels.gain_factor(p, x * e0)
        assert (g - 1.0) / (alpha * x * x / 2) == pytest.approx(1.0, abs=x * x)
    # 1 + alpha - g = alpha sech x < 2 alpha e^-x
    for x in (20.0, 50.0, 1e3, 1e6):
        g = _kernels.gain_factor(p, x * e0)
        assert 0.0 <= 1.0 + alpha - g <= 2.0 * alpha * math.exp(-x) + 1e-15
    x = np.linspace(0.0, 30.0, 301)
    g = np.array([_kernels.gain_factor(p, xi * e0) for xi in x])
    g_neg = np.array([_kernels.gain_factor(p, -xi * e0) for xi in x])
    twin = TwinPID(pid, 1e-4)
    g_ref = np.array([twin.gain(xi * e0) for xi in x])
    assert np.array_equal(g, g_neg)
    assert np.all(np.diff(g) >= 0.0)
    assert np.max(np.abs(g - g_ref)) < 1e-14


@pytest.mark.kernel
def test_nonlinear_gain_scales_proportional_action():
    alpha, e0 = 2.0, 1e-6
    T = 1e-4
    lin = PID(kp=1e3, ki=0.0, kd=0.0, derivative_cutoff_hz=100.0)
    nl = PID(
        kp=1e3, ki=0.0, kd=0.0, derivative_cutoff_hz=100.0, nonlinear_gain=alpha, nonlinear_width=e0
    )
    for e, factor in ((1e-3, 1.0 + alpha), (1e-12, 1.0)):
        u_nl = _kernels.pid_step(nl.pack(T), pid_init(), e, 0.0, 1e30)
        u_lin = _kernels.pid_step(lin.pack(T), pid_init(), e, 0.0, 1e30)
        assert u_nl == pytest.approx(factor * u_lin, rel=1e-12)


@pytest.mark.kernel
def test_zero_nonlinear_gain_is_exactly_the_linear_pid(stage):
    T = stage.control_period
    pid = PID.for_stage(stage, 80.0, 45.0, nonlinear_gain=0.0, nonlinear_width=1e-9)
    e, u_ff = random_errors_with_saturation(2000, seed=3, kp=pid.kp)
    p = pid.pack(T)
    s = pid_init()
    twin = TwinPID(pid, T)
    twin.gain = lambda e: 1.0  # the linear PID: g = 1
    u = [_kernels.pid_step(p, s, ek, fk, U_MAX) for ek, fk in zip(e, u_ff, strict=True)]
    u_ref = [twin.step(ek, fk, U_MAX) for ek, fk in zip(e, u_ff, strict=True)]
    assert u == u_ref
    assert np.array_equal(s, twin.state())


# -- 6. validation ----------------------------------------------------------------------

GOOD = dict(kp=1e4, ki=1e5, kd=50.0, derivative_cutoff_hz=1000.0)


@pytest.mark.parametrize(
    "field, value",
    [
        ("kp", 0.0),
        ("kp", -1.0),
        ("kp", float("nan")),
        ("kp", float("inf")),
        ("ki", -1.0),
        ("ki", float("nan")),
        ("kd", -1e-3),
        ("kd", float("nan")),
        ("derivative_cutoff_hz", 0.0),
        ("derivative_cutoff_hz", -5.0),
        ("derivative_cutoff_hz", float("nan")),
        ("nonlinear_gain", -0.1),
        ("nonlinear_gain", float("nan")),
        ("nonlinear_width", 0.0),
        ("nonlinear_width", float("nan")),
        ("kp", "fast"),
        ("kd", True),
    ],
)
def test_bad_pid_parameters_raise_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        PID(**{**GOOD, field: value})


@pytest.mark.parametrize("period", [0.0, -1e-4, float("nan")])
def test_bad_period_raises(period):
    with pytest.raises(ValueError, match="period"):
        PID(**GOOD).pack(period)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(bandwidth_hz=626.0), "bandwidth_hz"),  # above control_rate / 10
        (dict(bandwidth_hz=0.0), "bandwidth_hz"),
        (dict(bandwidth_hz=float("nan")), "bandwidth_hz"),
        (dict(phase_margin_deg=10.0), "phase_margin_deg"),
        (dict(phase_margin_deg=80.0), "phase_margin_deg"),
        (dict(phase_margin_deg=float("nan")), "phase_margin_deg"),
        (dict(integral_ratio=1.0), "integral_ratio"),
        (dict(integral_ratio=1e3), "integral_ratio"),
        (dict(nonlinear_gain=-1.0), "nonlinear_gain"),
        (dict(nonlinear_width=0.0), "nonlinear_width"),
        (dict(kp=1.0), "kp"),
        (dict(derivative_gain=1.0, gain=2.0), "derivative_gain, gain"),
    ],
)
def test_bad_tuning_arguments_raise_naming_the_field(stage, kwargs, field):
    with pytest.raises(ValueError, match=field):
        PID.for_stage(stage, **kwargs)


def test_for_stage_refuses_a_non_stage():
    with pytest.raises(ValueError, match="stage"):
        PID.for_stage({"mass": 10.0}, 80.0)


# -- the mode rule (issue 10), checked with the loop analysis on python-control -----------
@pytest.mark.parametrize("mode_hz", [150.0, 250.0, 400.0])
def test_design_on_a_stage_with_a_mode_keeps_the_mode_gain_stabilised(mode_hz):
    """PID.for_stage's mode rule (loop gain <= 1/2 over the resonance, see its docstring)
    at its highest crossover: the sampled loop (nanostage.analysis, python-control) is
    stable with peak |S| <= 2 and crosses over well below the mode."""
    from nanostage.analysis import analyze_loop
    from nanostage.mode import FlexibleMode

    stage = Stage.default().replace(mode=FlexibleMode(mode_hz, damping=0.02, mass_ratio=0.2))
    high = PID.max_bandwidth_hz(stage)
    assert high < mode_hz / 5
    loop = analyze_loop(stage, PID.for_stage(stage, high))
    assert loop.stable
    assert loop.peak_sensitivity <= 2.0
    assert loop.crossover_hz == pytest.approx(high, rel=0.05)


def test_unreachable_bandwidth_on_a_stage_with_a_mode_names_the_mode():
    from nanostage.mode import FlexibleMode

    stage = Stage.default().replace(mode=FlexibleMode(250.0))
    high = PID.max_bandwidth_hz(stage)
    with pytest.raises(ValueError, match=r"structural mode at 250 Hz") as info:
        PID.for_stage(stage, 80.0)
    assert f"{high:.4g} Hz" in str(info.value)
    PID.for_stage(stage, 0.999 * high)  # just below: tuned
    # the rigid stage is untouched by the rule
    assert PID.max_bandwidth_hz(Stage.default()) == pytest.approx(535.8, abs=0.05)
