"""Generalized Maxwell-slip model: Maxwell-slip hysteresis laws, a solve_ivp twin, stability.

Sources of the expected values:

- rate-independent limit (``s`` constant): the Maxwell-slip (Iwan 1966) virgin curve
  ``sum_i min(k_i x, alpha_i Fs)``, Masing's rule and wiping-out (non-local memory),
  Al-Bender, Lampaert, Swevers, IEEE TAC 50(11), 2005; Masing 1926;
- finite attraction ``C`` with a Stribeck curve: an independent hybrid integration
  with ``scipy.integrate.solve_ivp`` (Radau, rtol 1e-11) whose events locate every
  stick-to-slip transition (Lampaert et al., PhysCon 2003, eqs. of the element
  dynamics);
- the design curve of ``from_presliding``: closed forms derived in its docstring.

Agreement reached (figures printed by the tests, ``pytest -s``): virgin curve, Masing
branches and wiping-out to round-off (<= 1e-12 Fs, observed ~3e-15 N);
piecewise-constant velocity vs Radau 4.0e-13 N (Fc = 1 N); smooth velocity first order
(observed order 1.00), 2.2e-5 N at dt = 12.5 us away from the stick-slip jumps; driven
mass first order (order 1.00), position error 2.2e-4 of the stroke at dt = 5 us.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from nanostage.friction import GMS, _kernels, mass_response, response, stribeck_curve

# four unequal elements: break-away displacements alpha_i Fs / k_i = 0.375, 1.2, 3, 6 um
K = (4e5, 2.5e5, 1.5e5, 1e5)
ALPHA = (0.1, 0.2, 0.3, 0.4)
FS = 1.5
# Fs = Fc: the Stribeck curve is constant, the model is rate independent
RATE_INDEPENDENT = GMS(K, ALPHA, coulomb_force=FS, static_force=FS, stribeck_velocity=1e-4)
# finite attraction, Stribeck effect, element damping and viscous friction
STRIBECK = GMS(
    K,
    ALPHA,
    coulomb_force=1.0,
    static_force=FS,
    stribeck_velocity=1e-4,
    attraction=300.0,
    damping=(40.0, 25.0, 15.0, 10.0),
    viscous_coefficient=50.0,
)
ROUNDOFF = 1e-12 * FS


def naive_virgin(model: GMS, x: np.ndarray) -> np.ndarray:
    """``sum_i min(k_i x, alpha_i Fs)`` element by element, for ``x >= 0``."""
    out = np.zeros_like(x)
    for k, a in zip(model.stiffnesses, model.fractions, strict=True):
        out += np.minimum(k * x, a * model.static_force)
    return out


def legs(*pieces: tuple[int, float]) -> np.ndarray:
    """Velocity history made of ``(n_steps, velocity)`` legs."""
    return np.concatenate([np.full(n, v) for n, v in pieces])


def run(model: GMS, velocity: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Force after every step and the state after every step, through ``_kernels.step``."""
    p = model.pack()
    s = model.initial_state()
    force = np.empty(velocity.size)
    states = np.empty((velocity.size, s.size))
    for j, v in enumerate(velocity):
        force[j] = _kernels.step(model.code, p, s, v, math.nan, dt)
        states[j] = s
    return force, states


# ---------------------------------------------------------------------------------------
# rate-independent hysteresis laws
# ---------------------------------------------------------------------------------------


@pytest.mark.kernel
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_virgin_curve_is_the_maxwell_slip_curve(direction):
    # Al-Bender et al. 2005: with s constant each element is an elasto-slip
    # spring, F_i = min(k_i x, alpha_i Fs) on first loading
    dt = 1e-4
    v = legs((800, direction * 1e-4))  # 0 -> 8 um, beyond the last break-away (6 um)
    x = np.cumsum(v * dt)
    force = response(RATE_INDEPENDENT, v, dt)
    expected = direction * naive_virgin(RATE_INDEPENDENT, np.abs(x))
    assert np.max(np.abs(force - expected)) <= ROUNDOFF
    assert np.max(np.abs(RATE_INDEPENDENT.virgin_curve(x) - expected)) <= ROUNDOFF
    assert force[-1] == pytest.approx(direction * FS, rel=1e-12)


@pytest.mark.kernel
def test_virgin_curve_at_low_speed_with_a_stribeck_curve():
    # |v| << vs: s(v) = Fs - (Fs - Fc)(1 - exp(-(v/vs)^2)), within (Fs - Fc)(v/vs)^2 of Fs
    model = GMS(K, ALPHA, coulomb_force=1.0, static_force=FS, stribeck_velocity=1e-2)
    dt, v0 = 1e-2, 1e-6
    v = legs((800, v0))
    force = response(model, v, dt)
    expected = naive_virgin(model, np.cumsum(v * dt))
    bound = (FS - 1.0) * (v0 / 1e-2) ** 2 + ROUNDOFF
    assert np.max(np.abs(force - expected)) <= bound


@pytest.mark.kernel
@pytest.mark.parametrize("x_r_steps", [200, 800])  # 2 um: partly slipped; 8 um: gross slip
def test_masing_rule_after_a_reversal(x_r_steps):
    # Masing 1926; Al-Bender et al. 2005: the branch after a reversal at (x_r, F_r) is the
    # virgin curve scaled by two, F = F_r - 2 F_v((x_r - x)/2), down to x = -x_r
    dt = 1e-4
    v = legs((x_r_steps, 1e-4), (2 * x_r_steps, -1e-4))
    x = np.cumsum(v * dt)
    force = response(RATE_INDEPENDENT, v, dt)
    r = x_r_steps - 1
    after = slice(r + 1, None)
    expected = force[r] - 2.0 * naive_virgin(RATE_INDEPENDENT, (x[r] - x[after]) / 2.0)
    assert np.max(np.abs(force[after] - expected)) <= ROUNDOFF
    # the descending branch ends at the mirror point of the reversal
    assert force[-1] == pytest.approx(-force[r], abs=ROUNDOFF)


@pytest.mark.kernel
def test_inner_loop_is_wiped_out_when_it_closes():
    # non-local memory (Al-Bender et al. 2005): after the inner loop
    # x2 -> x3 -> x2 closes, the trajectory continues on the outer branch from x1 as if
    # the inner loop had not happened
    dt = 1e-4
    # 0 -> 5 um (x1) -> 1 um (x2) -> 3 um (x3) -> 1 um -> -5 um
    with_inner = legs((500, 1e-4), (400, -1e-4), (200, 1e-4), (800, -1e-4))
    direct = legs((500, 1e-4), (1000, -1e-4))
    f_inner, s_inner = run(RATE_INDEPENDENT, with_inner, dt)
    f_direct, s_direct = run(RATE_INDEPENDENT, direct, dt)
    # state on closing the inner loop equals the state at x2 on the direct path
    closed, at_x2 = 500 + 400 + 200 + 200 - 1, 500 + 400 - 1
    np.testing.assert_allclose(s_inner[closed], s_direct[at_x2], rtol=0, atol=1e-18)
    np.testing.assert_allclose(f_inner[closed + 1 :], f_direct[at_x2 + 1 :], rtol=0, atol=ROUNDOFF)
    # and the continuation is the Masing branch of the outer reversal (5 um, F1)
    x = np.cumsum(with_inner * dt)
    f1 = f_inner[499]
    tail = slice(closed + 1, None)
    expected = f1 - 2.0 * naive_virgin(RATE_INDEPENDENT, (x[499] - x[tail]) / 2.0)
    assert np.max(np.abs(f_inner[tail] - expected)) <= ROUNDOFF
    # inside the inner loop: the ascending Masing branch of the inner reversal (x2, F2)
    inner = slice(900, 1100)
    f2 = f_inner[899]
    expected = f2 + 2.0 * naive_virgin(RATE_INDEPENDENT, (x[inner] - x[899]) / 2.0)
    assert np.max(np.abs(f_inner[inner] - expected)) <= ROUNDOFF


@pytest.mark.kernel
def test_hysteresis_loop_closes_after_the_first_cycle_rate_independent():
    # Maxwell-slip: the state at the first reversal is reached again at every later
    # maximum, so the loop repeats exactly from the first cycle on (Al-Bender 2005)
    n, amplitude, period = 400, 4e-6, 0.04
    dt = period / n
    t = (np.arange(3 * n) + 0.5) * dt
    v = amplitude * 2 * np.pi / period * np.cos(2 * np.pi * t / period)
    force = response(RATE_INDEPENDENT, v, dt).reshape(3, n)
    assert np.max(np.abs(force[2] - force[1])) <= ROUNDOFF
    # after the first reversal (quarter period) cycle 1 is on the loop too
    assert np.max(np.abs(force[1, n // 4 :] - force[0, n // 4 :])) <= ROUNDOFF
    # but not on the virgin quarter: the loop is a different curve
    assert np.max(np.abs(force[1, : n // 4] - force[0, : n // 4])) > 0.1 * FS


@pytest.mark.kernel
def test_hysteresis_loop_closes_with_stribeck_and_finite_attraction():
    # gross sliding at up to 4 vs: slipping elements forget their entry state as
    # exp(-C t / s(v)), C t / s > 10 per half cycle here, so the loop closes to round-off
    n, period = 1000, 0.1
    dt = period / n
    t = (np.arange(3 * n) + 0.5) * dt
    v = 4e-4 * np.cos(2 * np.pi * t / period)
    force = response(STRIBECK, v, dt).reshape(3, n)
    assert np.max(np.abs(force[2] - force[1])) <= 1e-9 * FS
    assert np.max(np.abs(force[1] - force[0])) > 0.1 * FS


# ---------------------------------------------------------------------------------------
# from_presliding: the design curve
# ---------------------------------------------------------------------------------------


def test_from_presliding_parabola_closed_forms():
    fs, delta, n = 1.5, 2e-6, 10
    model = GMS.from_presliding(1.0, fs, delta, n_elements=n, stribeck_velocity=1e-3)
    k = np.array(model.stiffnesses)
    breakaway = np.array(model.fractions) * fs / k
    # docstring: k_i = 2 Fs / (N delta), Delta_i = (i - 1/2) delta / N, sum alpha = 1
    np.testing.assert_allclose(k, 2 * fs / (n * delta), rtol=1e-12)
    np.testing.assert_allclose(breakaway, (np.arange(1, n + 1) - 0.5) * delta / n, rtol=1e-12)
    assert math.fsum(model.fractions) == pytest.approx(1.0, abs=1e-15)

    def parabola(x):
        return fs * (2 * x / delta - (x / delta) ** 2)

    # tangent at x_j = j delta / N, excess Fs / (4 N^2) at the break points, above elsewhere
    nodes = np.arange(n + 1) * delta / n
    assert np.max(np.abs(naive_virgin(model, nodes) - parabola(nodes))) <= 1e-12 * fs
    np.testing.assert_allclose(
        naive_virgin(model, breakaway) - parabola(breakaway), fs / (4 * n**2), rtol=1e-9
    )
    x = np.linspace(0.0, delta, 20_001)
    excess = naive_virgin(model, x) - parabola(x)
    assert excess.min() >= -1e-12 * fs
    assert excess.max() <= fs / (4 * n**2) * (1 + 1e-9)
    # the alternative break points i delta / N (k = 2 Fs / ((N + 1) delta) for sum alpha = 1)
    # miss the parabola by Fs j (N - j) / (N^2 (N + 1)), O(Fs / N)
    alt = GMS(
        (2 * fs / ((n + 1) * delta),) * n,
        tuple(2 * np.arange(1, n + 1) / (n * (n + 1))),
        coulomb_force=1.0,
        static_force=fs,
        stribeck_velocity=1e-3,
    )
    j = np.arange(n + 1)
    np.testing.assert_allclose(
        parabola(nodes) - naive_virgin(alt, nodes),
        fs * j * (n - j) / (n**2 * (n + 1)),
        atol=1e-12 * fs,
    )


def test_from_presliding_cattaneo_mindlin_curve():
    # n = 3/2: F = Fs (1 - (1 - x/delta)^(3/2)) (Mindlin & Deresiewicz 1953)
    fs, delta, n = 2.0, 5e-6, 12
    model = GMS.from_presliding(
        1.0, fs, delta, n_elements=n, stribeck_velocity=1e-3, presliding_exponent=1.5
    )
    k = np.array(model.stiffnesses)
    assert k.sum() == pytest.approx(1.5 * fs / delta, rel=1e-12)  # F'(0)
    assert math.fsum(model.fractions) == pytest.approx(1.0, abs=1e-15)
    breakaway = np.array(model.fractions) * fs / k
    assert np.all(np.diff(breakaway) > 0) and breakaway[-1] < delta

    def curve(x):
        return fs * (1 - (1 - np.clip(x / delta, 0, 1)) ** 1.5)

    nodes = np.arange(n + 1) * delta / n
    assert np.max(np.abs(naive_virgin(model, nodes) - curve(nodes))) <= 1e-12 * fs
    x = np.linspace(0.0, 1.2 * delta, 24_001)
    excess = naive_virgin(model, x) - curve(x)
    # concave curve: tangents lie above it; the excess in a cell of width h is at most the
    # height of the tangent triangle over the chord, <= h (F'(a) - F'(b)) / 4 = h k_i / 4
    assert excess.min() >= -1e-12 * fs
    assert excess.max() <= delta / n * k.max() / 4


@pytest.mark.kernel
def test_from_presliding_simulated_virgin_curve_follows_the_parabola():
    fs, delta, n = 1.5, 3e-6, 8
    model = GMS.from_presliding(fs, fs, delta, n_elements=n, stribeck_velocity=1e-3)
    dt = 1e-4
    v = legs((400, 1e-4))  # to 4 um > delta
    x = np.cumsum(v * dt)
    force = response(model, v, dt)
    u = np.clip(x / delta, 0, 1)
    error = force - fs * (2 * u - u**2)
    assert error.min() >= -1e-12 * fs
    assert error.max() <= fs / (4 * n**2) * (1 + 1e-9)
    assert force[-1] == pytest.approx(fs, rel=1e-12)


def test_from_presliding_shares_damping_in_proportion_to_stiffness():
    model = GMS.from_presliding(
        1.0, 1.5, 2e-6, n_elements=5, stribeck_velocity=1e-3, presliding_exponent=1.5, damping=30.0
    )
    d = np.array(model.damping)
    k = np.array(model.stiffnesses)
    assert d.sum() == pytest.approx(30.0, rel=1e-12)
    np.testing.assert_allclose(d / k, 30.0 / k.sum(), rtol=1e-12)


# ---------------------------------------------------------------------------------------
# steady state and slip dynamics
# ---------------------------------------------------------------------------------------


@pytest.mark.kernel
@pytest.mark.parametrize("v0", [-3e-4, 5e-5, 2e-3])
def test_constant_velocity_reaches_steady_state(v0):
    # at constant v every element enters slip on its limit alpha_i s(v) sgn(v) and stays
    # there (dz/dt = 0) once the last one breaks away (6 um): F = sgn(v) s(v) + sigma2 v
    dt = 1e-4
    force = response(STRIBECK, np.full(2000, v0), dt)
    assert force[-1] == pytest.approx(float(STRIBECK.steady_state(v0)), abs=1e-12)


def test_steady_state_is_vectorised():
    v = np.array([[-1e-3, 0.0], [1e-5, 1e-3]])
    f = STRIBECK.steady_state(v)
    g = stribeck_curve(v, 1.0, FS, 1e-4, 2.0)
    assert f.shape == v.shape
    np.testing.assert_allclose(f, np.sign(v) * g + 50.0 * v, rtol=1e-15)
    assert f[0, 1] == 0.0


@pytest.mark.kernel
def test_slip_force_rate_follows_the_attraction_law():
    # Lampaert et al. 2003: slipping, dF_i/dt = C (alpha_i sgn(v) - F_i / s(v)); held v,
    # F_i(t) = alpha_i s + (F_i(0) - alpha_i s) exp(-C t / s). After sliding fast
    # (F_1 = alpha Fc) a slow step keeps the element slipping with a force rate set by
    # C, not by v, so the damping term d dz/dt is not bounded by d |v|.
    fc, fs, vs, c, k, d = 1.0, 1.5, 1e-4, 300.0, 1e5, 1e3
    model = GMS((k,), (1.0,), fc, fs, vs, attraction=c, damping=(d,))
    p = model.pack()
    s = model.initial_state()
    for _ in range(2000):  # at 100 vs: s = Fc, C t / s = 600
        _kernels.step(model.code, p, s, 1e-2, math.nan, 1e-3)
    assert k * s[0] == pytest.approx(fc, rel=1e-12) and s[1] == 1.0
    v_slow, dt = 1e-7, 1e-4
    force = _kernels.step(model.code, p, s, v_slow, math.nan, dt)
    g = float(stribeck_curve(v_slow, fc, fs, vs, 2.0))
    f1 = g + (fc - g) * math.exp(-c * dt / g)
    expected = f1 + d * (c / k) * (1.0 - f1 / g)
    assert s[1] == 1.0
    assert k * s[0] == pytest.approx(f1, rel=1e-13)
    assert force == pytest.approx(expected, rel=1e-13)
    # above Fs + d |v|: the bound with d |v| alone fails for d C / (k s) > 1 (here 2)
    assert force > fs + d * v_slow + 0.4


@pytest.mark.kernel
def test_slipping_element_is_frozen_at_zero_velocity_and_resumes():
    # v = 0: dz/dt = 0 in both modes; the same direction afterwards keeps it slipping,
    # the opposite direction makes it stick (Lampaert et al. 2003)
    v = legs((100, 1e-3), (50, 0.0))
    f, states = run(STRIBECK, v, 1e-4)
    # state [z, mode, dz/dt] per element: frozen means z and mode kept, rate 0
    np.testing.assert_array_equal(states[-1, :8], states[99, :8])
    assert np.all(states[-1, 4:8] == 1.0) and np.all(states[-1, 8:] == 0.0)
    assert f[-1] == pytest.approx(sum(k * z for k, z in zip(K, states[99, :4], strict=True)))
    s = states[-1].copy()
    _kernels.step(STRIBECK.code, STRIBECK.pack(), s, -1e-6, math.nan, 1e-4)
    # sticking again: dz/dt = v
    assert np.all(s[4:8] == 0.0) and np.all(s[8:] == -1e-6)
    np.testing.assert_allclose(s[:4], states[-1, :4] - 1e-10, rtol=0, atol=1e-22)


# ---------------------------------------------------------------------------------------
# independent twin: hybrid integration with solve_ivp events
# ---------------------------------------------------------------------------------------


class HybridReference:
    """GMS element forces ``F_i = k_i z_i`` integrated by Radau between mode switches.

    Within an interval of constant velocity sign ``sigma``: sticking elements
    ``dF_i/dt = k_i v``, slipping ones ``dF_i/dt = C (alpha_i sigma - F_i / s(v))``; a
    terminal event ``alpha_i s(v) - sigma F_i = 0`` switches element ``i`` to slip. On
    entering the interval, elements slipping against ``sigma`` stick, sticking ones at or
    beyond ``sigma alpha_i s(v)`` slip. ``v = 0``: frozen.
    """

    def __init__(self, model: GMS, rtol: float = 1e-11, atol: float = 1e-13):
        self.m = model
        self.k = np.array(model.stiffnesses)
        self.alpha = np.array(model.fractions)
        self.d = np.array(model.damping)
        self.rtol, self.atol = rtol, atol
        self.beyond_at_entry = 0
        self.events = []

    def g(self, v):
        m = self.m
        return float(
            stribeck_curve(
                v, m.coulomb_force, m.static_force, m.stribeck_velocity, m.stribeck_exponent
            )
        )

    def rates(self, F, modes, v):
        if v == 0.0:
            return np.zeros_like(F)
        slip = self.m.attraction * (self.alpha * np.sign(v) - F / self.g(v))
        return np.where(modes == 0, self.k * v, slip)

    def force(self, F, modes, v):
        dz = self.rates(F, modes, v) / self.k
        return F.sum() + self.d @ dz + self.m.viscous_coefficient * v

    def enter(self, F, modes, sigma, v0):
        limit = self.alpha * self.g(v0)
        for i in range(F.size):
            if modes[i] == -sigma:
                modes[i] = 0
            if modes[i] == 0 and sigma * F[i] >= limit[i]:
                modes[i] = sigma
                self.beyond_at_entry += 1

    def segment(self, vfun, t0, t1, F, modes, sigma):
        """Integrate over ``[t0, t1]`` (``sgn v = sigma``); returns F, modes, pieces."""
        self.enter(F, modes, sigma, vfun(t0))
        pieces = []
        t = t0
        while True:
            stick = np.flatnonzero(modes == 0)
            frozen = modes.copy()
            events = []
            for i in stick:

                def limit(tt, y, i=i):
                    return self.alpha[i] * self.g(vfun(tt)) - sigma * y[i]

                limit.terminal, limit.direction = True, -1
                events.append(limit)
            sol = solve_ivp(
                lambda tt, y: self.rates(y, frozen, vfun(tt)),  # noqa: B023
                (t, t1),
                F,
                method="Radau",
                rtol=self.rtol,
                atol=self.atol,
                events=events or None,
                dense_output=True,
            )
            assert sol.success, sol.message
            pieces.append((t, sol.t[-1], sol.sol, frozen))
            F = sol.y[:, -1].copy()
            if sol.status != 1:
                return F, modes, pieces
            j = next(j for j, te in enumerate(sol.t_events) if te.size)
            i = stick[j]
            t = sol.t_events[j][0]
            F = sol.y_events[j][0].copy()
            F[i] = sigma * self.alpha[i] * self.g(vfun(t))
            modes[i] = sigma
            self.events.append(t)

    def evaluate(self, vfun, pieces, times):
        out = np.empty_like(times)
        for j, tt in enumerate(times):
            _, _, sol, modes = next(p for p in pieces if p[0] <= tt <= p[1])
            out[j] = self.force(sol(tt), modes, vfun(tt))
        return out


def test_piecewise_constant_velocity_matches_radau_reference():
    # velocity held over each step: the kernel's exponential/clamp update is the exact
    # solution, so it must match the events-resolved Radau solution to its tolerance.
    # The history creeps (s ~ Fs), jumps to 5 vs (elements beyond their new limit slip at
    # once), dwells at v = 0 (slipping frozen), resumes, reverses through a sine.
    dt = 1e-3
    v = np.concatenate(
        (
            np.full(50, 2e-5),
            np.full(20, 5e-4),
            np.zeros(3),
            np.full(10, 5e-4),
            -4e-4 * np.sin(np.pi * (np.arange(100) + 0.5) / 100),
            np.full(20, 1e-5),
            np.full(20, -2e-4),
        )
    )
    kernel = response(STRIBECK, v, dt)
    ref = HybridReference(STRIBECK)
    F, modes = np.zeros(4), np.zeros(4)
    expected = np.empty_like(v)
    for j, vj in enumerate(v):
        sigma = int(np.sign(vj))
        if sigma:
            F, modes, _ = ref.segment(lambda tt, vj=vj: vj, j * dt, (j + 1) * dt, F, modes, sigma)
        expected[j] = ref.force(F, modes, vj)
    err = np.max(np.abs(kernel - expected))
    print(f"piecewise-constant v: max |F - F_radau| = {err:.2e} N (Fc = 1 N)")
    assert ref.beyond_at_entry > 0 and len(ref.events) > 0  # both switch paths exercised
    # Radau rtol 1e-11 on forces of order 1 N, accumulated over ~200 restarts
    assert err <= 1e-9


def test_smooth_velocity_converges_to_radau_reference_first_order():
    # v(t) = V sin(2 pi t / T) for 1.5 periods: gross sliding at 4 vs, two reversals.
    # Kernel: v sampled at step midpoints and held. F jumps by d_i v at every
    # stick-to-slip event (dz_i/dt: v -> 0), so samples within a step of an event are
    # compared separately.
    period, amplitude, t_end = 0.1, 4e-4, 0.15

    def vfun(t):
        return amplitude * math.sin(2 * math.pi * t / period)

    ref = HybridReference(STRIBECK)
    F, modes, pieces = np.zeros(4), np.zeros(4), []
    for a, b, sigma in [(0.0, period / 2, 1), (period / 2, period, -1), (period, t_end, 1)]:
        F, modes, p = ref.segment(vfun, a, b, F, modes, sigma)
        pieces += p
    events = np.array(ref.events)
    assert events.size == 12  # 4 elements, 3 loadings
    errors = []
    accel = amplitude * 2 * math.pi / period
    for dt in (1e-4, 5e-5, 2.5e-5, 1.25e-5):
        n = round(t_end / dt)
        t_mid = (np.arange(n) + 0.5) * dt
        kernel = response(STRIBECK, amplitude * np.sin(2 * np.pi * t_mid / period), dt)
        t_end_step = (np.arange(n) + 1) * dt
        expected = ref.evaluate(vfun, pieces, t_end_step)
        near = np.any(np.abs(t_end_step[:, None] - events[None, :]) < dt, axis=1)
        err = np.abs(kernel - expected)
        errors.append(err[~near].max())
        # at an event: the jump d_i |v| plus the first-order error
        jump = max(STRIBECK.damping) * amplitude
        assert err[near].max() <= jump + 2 * errors[-1]
    errors = np.array(errors)
    order = np.log2(errors[:-1] / errors[1:])
    print(f"smooth v: max error {errors} N, observed order {order}")
    assert np.all(order > 0.9)
    # yardstick: the force change over one step, (sum d + sigma2) |dv/dt| dt + sum k |v| dt
    yardstick = (sum(STRIBECK.damping) + 50.0) * accel + sum(K) * amplitude
    assert np.all(errors <= yardstick * np.array([1e-4, 5e-5, 2.5e-5, 1.25e-5]))


def test_mass_on_gms_driven_by_force_ramp_matches_radau_reference():
    # m dv/dt = r t - F through pre-sliding, element break-aways and gross sliding with
    # the Stribeck drop; the reference integrates [x, v, F_1..F_N] with stick->slip events
    # (the velocity stays positive: a velocity-zero event would fail the test).
    model, mass, rate, t_end = STRIBECK, 0.5, 30.0, 0.08
    k, alpha, d = np.array(K), np.array(ALPHA), np.array(model.damping)
    ref = HybridReference(model)

    def rhs(modes):
        def f(t, y):
            dF = ref.rates(y[2:], modes, y[1])
            friction = y[2:].sum() + d @ (dF / k) + model.viscous_coefficient * y[1]
            return np.concatenate(([y[1], (rate * t - friction) / mass], dF))

        return f

    def reverses(t, y):
        return y[1] if t > 0.0 else 1.0

    reverses.terminal, reverses.direction = True, -1
    y, modes, t, pieces = np.zeros(6), np.zeros(4), 0.0, []
    while True:
        stick = np.flatnonzero(modes == 0)
        events = []
        for i in stick:

            def limit(tt, yy, i=i):
                return alpha[i] * ref.g(yy[1]) - yy[2 + i]

            limit.terminal, limit.direction = True, -1
            events.append(limit)
        sol = solve_ivp(
            rhs(modes.copy()),
            (t, t_end),
            y,
            method="Radau",
            rtol=1e-11,
            atol=1e-14,
            events=[*events, reverses],
            dense_output=True,
        )
        assert sol.success, sol.message
        pieces.append((t, sol.t[-1], sol.sol))
        if sol.status != 1:
            break
        j = next(j for j, te in enumerate(sol.t_events) if te.size)
        assert j < len(stick), "velocity reversal: outside the scope of this reference"
        t, y = sol.t_events[j][0], sol.y_events[j][0].copy()
        y[2 + stick[j]] = alpha[stick[j]] * ref.g(y[1])
        modes[stick[j]] = 1
    assert np.all(modes == 1)  # gross sliding reached

    def reference(times):
        return np.array([next(p[2](tt) for p in pieces if p[0] <= tt <= p[1]) for tt in times])

    errors = []
    for dt in (2e-5, 1e-5, 5e-6):
        n = round(t_end / dt)
        r = mass_response(model, mass, dt, rate * (np.arange(n) + 0.5) * dt)
        exact = reference(r.t)
        errors.append(np.max(np.abs(r.position - exact[:, 0])) / np.max(np.abs(exact[:, 0])))
        assert np.max(np.abs(r.velocity - exact[:, 1])) <= 1e-3 * np.max(exact[:, 1])
    errors = np.array(errors)
    order = np.log2(errors[:-1] / errors[1:])
    print(f"mass: relative position error {errors}, observed order {order}")
    assert np.all(order > 0.9)  # semi-implicit Euler and held velocity: first order
    assert errors[-1] <= 1e-3


# ---------------------------------------------------------------------------------------
# stability and bounds
# ---------------------------------------------------------------------------------------


def force_bound(model: GMS, v: float) -> float:
    """Largest ``|F|`` the model can output at velocity ``v`` (see the derivation below).

    ``|k_i z_i| <= alpha_i Fs`` always (sticking moves ``k_i z_i`` toward
    ``sgn(v) alpha_i s(v)`` and is clamped there, slipping relaxes between its value and
    that limit), so ``|sum k_i z_i| <= Fs``. ``|dz_i/dt| = |v|`` for a sticking element;
    a slipping one has ``sgn(v) k_i z_i`` in ``[alpha_i Fc, alpha_i Fs]`` and
    ``dz_i/dt = -(C / s)(z_i - sgn(v) alpha_i s / k_i)``, so
    ``|dz_i/dt| <= C alpha_i (Fs - Fc) / (k_i s(v))`` (0 for ``C = inf``, ``Fs = Fc``).
    """
    k = np.array(model.stiffnesses)
    alpha = np.array(model.fractions)
    d = np.array(model.damping)
    fs, fc = model.static_force, model.coulomb_force
    g = float(stribeck_curve(v, fc, fs, model.stribeck_velocity, model.stribeck_exponent))
    if math.isinf(model.attraction) or fs == fc:
        slip_rate = np.zeros_like(k)
    else:
        slip_rate = model.attraction * alpha * (fs - fc) / (k * g)
    return fs + float(d @ np.maximum(abs(v), slip_rate)) + model.viscous_coefficient * abs(v)


def check_bounded(model: GMS, velocity: np.ndarray, dt: float) -> None:
    force, states = run(model, velocity, dt)
    n = model.n_elements
    assert np.all(np.isfinite(force)) and np.all(np.isfinite(states))
    cap = np.array(model.fractions) * model.static_force
    assert np.all(np.abs(states[:, :n] * np.array(model.stiffnesses)) <= cap * (1 + 1e-12))
    assert np.all(np.isin(states[:, n : 2 * n], (-1.0, 0.0, 1.0)))
    bound = np.array([force_bound(model, v) for v in velocity])
    assert np.all(np.abs(force) <= bound * (1 + 1e-12))


@pytest.mark.kernel
@pytest.mark.parametrize("attraction", [1e4, math.inf])
def test_stiff_elements_at_25_khz_stay_bounded(attraction):
    # sum k_i = 2 Fs / delta = 1e8 N/m, dt = 40 us, |v| up to 0.1 m/s (4 um per step,
    # 130 times the pre-sliding distance)
    model = GMS.from_presliding(
        1.0,
        1.5,
        3e-8,
        n_elements=10,
        stribeck_velocity=1e-3,
        attraction=attraction,
        damping=1e3,
        viscous_coefficient=0.4,
    )
    assert sum(model.stiffnesses) == pytest.approx(1e8, rel=1e-12)
    rng = np.random.default_rng(20050611)
    v = np.repeat(rng.uniform(-0.1, 0.1, 300), rng.integers(1, 8, 300))
    v[rng.integers(0, v.size, 50)] = 0.0
    check_bounded(model, v, 4e-5)


@st.composite
def models(draw):
    n = draw(st.integers(1, 6))
    k = [10 ** draw(st.floats(2, 9)) for _ in range(n)]
    raw = np.array([draw(st.floats(0.01, 1.0)) for _ in range(n)])
    fc = 10 ** draw(st.floats(-3, 2))
    fs = fc * (1 + draw(st.floats(0, 3)))
    attraction = draw(st.one_of(st.just(math.inf), st.floats(-1, 6).map(lambda e: 10**e)))
    damping = draw(
        st.one_of(st.none(), st.lists(st.floats(0, 1e3), min_size=n, max_size=n).map(tuple))
    )
    return GMS(
        tuple(k),
        tuple(raw / raw.sum()),
        coulomb_force=fc,
        static_force=fs,
        stribeck_velocity=10 ** draw(st.floats(-6, -1)),
        stribeck_exponent=draw(st.floats(0.5, 3)),
        attraction=attraction,
        damping=damping,
        viscous_coefficient=draw(st.floats(0, 100)),
    )


velocities = st.lists(
    st.one_of(
        st.just(0.0),
        st.tuples(st.sampled_from([-1.0, 1.0]), st.floats(-8, 0)).map(lambda p: p[0] * 10 ** p[1]),
    ),
    min_size=1,
    max_size=120,
)


@pytest.mark.kernel
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(model=models(), v=velocities, log_dt=st.floats(-6, -2))
def test_property_outputs_finite_and_bounded(model, v, log_dt):
    check_bounded(model, np.array(v), 10**log_dt)


# ---------------------------------------------------------------------------------------
# parameters
# ---------------------------------------------------------------------------------------


def test_parameters_stored_as_tuples_frozen_hashable_and_packed():
    model = GMS(np.array(K), list(ALPHA), 1.0, FS, 1e-4, attraction=300.0)
    assert model.stiffnesses == K and isinstance(model.fractions, tuple)
    assert model.damping == (0.0,) * 4
    assert hash(model) == hash(GMS(K, ALPHA, 1.0, FS, 1e-4, attraction=300.0))
    with pytest.raises(AttributeError):
        model.coulomb_force = 2.0  # type: ignore[misc]
    assert model.n_states == 12 and model.initial_state().shape == (12,)
    p = model.pack()
    assert p.dtype == np.float64 and p.size == 7 + 4 * 4
    np.testing.assert_array_equal(p[:7], [4, 1.0, FS, 1e-4, 2.0, 300.0, 0.0])
    np.testing.assert_array_equal(p[7:11], K)
    np.testing.assert_array_equal(p[11:15], ALPHA)
    np.testing.assert_array_equal(p[19:23], np.array(ALPHA) / np.array(K))


BAD = [
    ({"stiffnesses": (1e5, -1.0)}, "stiffnesses[1]"),
    ({"stiffnesses": ()}, "stiffnesses"),
    ({"stiffnesses": (1e5, math.nan)}, "stiffnesses"),
    ({"fractions": (0.5, 0.6)}, "fractions must sum to 1"),
    ({"fractions": (1.2, -0.2)}, "fractions[1]"),
    ({"fractions": (1.0,)}, "fractions must have one entry per element"),
    ({"damping": (1.0,)}, "damping must have one entry per element"),
    ({"damping": (1.0, -1.0)}, "damping[1]"),
    ({"coulomb_force": 0.0}, "coulomb_force"),
    ({"static_force": 0.5}, "static_force"),
    ({"stribeck_velocity": 0.0}, "stribeck_velocity"),
    ({"stribeck_exponent": -1.0}, "stribeck_exponent"),
    ({"attraction": 0.0}, "attraction"),
    ({"attraction": math.nan}, "attraction"),
    ({"attraction": True}, "attraction"),
    ({"attraction": "fast"}, "attraction"),
    ({"viscous_coefficient": -1.0}, "viscous_coefficient"),
]


@pytest.mark.parametrize(("change", "message"), BAD)
def test_bad_parameters_raise_naming_the_field(change, message):
    kwargs = dict(
        stiffnesses=(1e5, 2e5),
        fractions=(0.5, 0.5),
        coulomb_force=1.0,
        static_force=1.5,
        stribeck_velocity=1e-3,
    )
    kwargs.update(change)
    with pytest.raises(ValueError, match=f"^{message.replace('[', '.').replace(']', '.')}"):
        GMS(**kwargs)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"presliding_distance": 0.0}, "presliding_distance"),
        ({"n_elements": 0}, "n_elements"),
        ({"n_elements": 2.5}, "n_elements"),
        ({"presliding_exponent": 1.0}, "presliding_exponent"),
        ({"damping": -1.0}, "damping"),
        ({"static_force": -1.0}, "static_force"),
        ({"static_force": 0.5}, "static_force"),
        ({"attraction": -3.0}, "attraction"),
    ],
)
def test_from_presliding_bad_parameters_raise_naming_the_field(change, message):
    kwargs = dict(
        coulomb_force=1.0, static_force=1.5, presliding_distance=2e-6, stribeck_velocity=1e-3
    )
    kwargs.update(change)
    with pytest.raises(ValueError, match=f"^{message}"):
        GMS.from_presliding(**kwargs)


def test_fraction_rounding_within_tolerance_is_accepted():
    GMS((1e5,) * 3, (1 / 3, 1 / 3, 1 / 3 + 5e-10), 1.0, 1.5, 1e-3)
    with pytest.raises(ValueError, match="fractions must sum to 1"):
        GMS((1e5,) * 3, (1 / 3, 1 / 3, 1 / 3 + 2e-9), 1.0, 1.5, 1e-3)
