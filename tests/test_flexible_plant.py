"""The flexible plant of issue 10: a structural mode, a command delay, Hall commutation.

Checked against the outside world: SciPy (``signal.cont2discrete``/``dlsim`` of the
continuous two-mass transfer function, ``integrate.solve_ivp`` with Radau, the plain twin
with its own ``linalg.expm``), the two-body closed forms (poles
``-zeta w +- j w sqrt(1 - zeta^2)``, mass line ``1 / (M s^2)``, static deflection
``d = m2 F / (M k)`` under a constant force, the clamped oscillator
``sqrt(k / m2)``) and the six-step commutation factor ``cos(theta - theta_hat)``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, signal

import naive
from nanostage import PID, FlexibleMode, KalmanFrictionObserver, Stage, simulate, sine
from nanostage import stage as st
from nanostage.friction import Stribeck
from nanostage.friction._kernels import STATIC
from nanostage.friction._kernels import static as static_kernel
from nanostage.sim import _loop
from nanostage.sim.simulate import reference_at_control_rate
from test_simulate import LUGRE, _lugre_stage

MODE = FlexibleMode(250.0, damping=0.02, mass_ratio=0.2)


def _frictionless():
    """The static kernel with Fc = Fs = sigma2 = 0: F = 0 at every step.

    The public Coulomb and Stribeck models refuse a zero force, so the packed parameters
    are written directly (layout of friction/_kernels/static.py).
    """
    p = np.zeros(static_kernel.N_PARAMS)
    p[static_kernel.VS] = 1.0
    p[static_kernel.DELTA] = 2.0
    return (STATIC, p, np.zeros(0))


def _plain(**changes) -> Stage:
    """A noiseless stage with an ideal DAC and sensor, the given changes applied."""
    base = Stage.default().replace(
        sensor_noise=0.0, force_noise=0.0, sensor_resolution=0.0, dac_bits=0
    )
    return base.replace(**changes)


def _open_loop(stage, current, friction=None, x0=0.0):
    """Trace and final carry of the plant driven by ``current`` (one value per period)."""
    sp = stage.pack()
    if friction is None:
        f = stage.friction
        friction = (f.code, f.pack(), f.initial_state())
    trace = np.zeros((current.size, _loop.N_TRACE))
    carry = _loop.loop_init(sp, x0)
    _loop.open_loop(
        sp, friction, np.ascontiguousarray(current, float), np.random.default_rng(0), trace, carry
    )
    return trace, carry


def _ss(stage):
    """State space of ``k_A X2(s) / F(s)`` (current to sensed position) from the TF."""
    num, den = stage.force_to_position()
    return signal.tf2ss(stage.force_constant * num, den)


@pytest.mark.kernel
def test_kernel_is_the_zoh_discretisation_of_the_two_mass_transfer_function():
    # scipy.signal.cont2discrete(method="zoh") of k_A (c s + k) / (s^2 (m1 m2 s^2 +
    # M (c s + k))) at the control period, driven by the same held currents: the kernel's
    # substeps with the current held compose to the ZOH over the period
    stage = _plain(mode=MODE, substeps=2)
    rng = np.random.default_rng(1)
    current = 0.05 * rng.standard_normal(60)
    trace, _ = _open_loop(stage, current, _frictionless())
    a, b, c, d = _ss(stage)
    ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), stage.control_period, "zoh")
    _, y, _ = signal.dlsim((ad, bd, cd, dd, stage.control_period), current)
    # dlsim's y[k] and the trace row k: the state at the start of period k
    ref = y[:, 0]
    assert np.abs(trace[:, _loop.T_X] - ref).max() <= 1e-9 * np.abs(ref).max()


@pytest.mark.kernel
def test_kernel_tables_have_the_mode_poles_and_the_rigid_body_pole():
    # eigenvalues of the ZOH transition = exp(s dt) for s in {0, 0, -zeta w +- j wd}:
    # the resonance at the stated frequency and damping (w^2 = k (m1 + m2) / (m1 m2))
    stage = _plain(mode=FlexibleMode(180.0, damping=0.05, mass_ratio=0.3))
    p = stage.pack()
    free = p[st.ZOH : st.ZOH_CLAMPED].reshape(4, 4)
    ad = np.zeros((4, 4))
    ad[:, 1:] = free[:, :3]
    ad[0, 0] = 1.0
    dt = 1 / stage.sensor_rate
    w, zeta = 2 * math.pi * 180.0, 0.05
    s = w * (-zeta + 1j * math.sqrt(1 - zeta**2))
    want = np.sort_complex(np.exp(np.array([0, 0, s, s.conjugate()]) * dt))
    got = np.sort_complex(np.linalg.eigvals(ad))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-7)
    # clamped body 2 (body 1 held by the guides): w_c^2 = k / m2
    k, m2 = stage.mode.stiffness(stage.mass), stage.mass * 0.3
    c = stage.mode.damper(stage.mass)
    sc = np.roots([m2, c, k])
    got_c = np.sort_complex(np.linalg.eigvals(p[st.ZOH_CLAMPED :].reshape(2, 2)))
    np.testing.assert_allclose(got_c, np.sort_complex(np.exp(sc * dt)), rtol=0, atol=1e-12)


def test_transfer_function_resonance_and_mass_line():
    # scipy.signal.freqs of X2 / F: |P| peaks at the stated frequency (within the damped
    # shift), follows 1 / (M w^2) far below it, and the phase drops from -180 to about
    # -360 degrees through the resonance (non-collocated: no anti-resonance before it)
    stage = _plain(mode=MODE)
    num, den = stage.force_to_position()
    f = np.geomspace(10.0, 2000.0, 4001)
    _, h = signal.freqs(num, den, worN=2 * np.pi * f)
    mag = np.abs(h) * stage.mass * (2 * np.pi * f) ** 2
    assert f[np.argmax(mag)] == pytest.approx(250.0, rel=2e-3)
    # quasi-static: the two bodies move as one, |P| M w^2 -> 1
    assert mag[0] == pytest.approx(1.0, rel=2e-3)
    assert not (np.diff(mag[f < 250.0]) < 0).any()  # rises to the peak: no anti-resonance
    # peak height of a lightly damped pole pair, 1 / (2 zeta), times the zero's gain
    assert mag.max() == pytest.approx(1 / (2 * MODE.damping), rel=0.02)
    phase = np.degrees(np.unwrap(np.angle(h)))
    phase -= 360.0 * np.round((phase[0] + 180.0) / 360.0)  # the double integrator's -180
    assert phase[0] == pytest.approx(-180.0, abs=0.5)
    assert phase[np.searchsorted(f, 600.0)] == pytest.approx(-360.0, abs=15.0)
    # collocated body 1 would show the anti-resonance at sqrt(k / m2): not the sensed one
    rigid_num, rigid_den = _plain().force_to_position()
    np.testing.assert_array_equal(rigid_den, [stage.mass, 0.0, 0.0])
    assert rigid_num.tolist() == [1.0]


@pytest.mark.kernel
def test_kernel_linear_part_matches_radau():
    # scipy.integrate.solve_ivp (Radau, rtol 1e-11) of m1 x1'' = F - k d - c d',
    # m2 x2'' = k d + c d', F = k_A i held over each control period
    stage = _plain(mode=FlexibleMode(300.0, damping=0.1, mass_ratio=0.25), substeps=3)
    current = 0.2 * np.sin(2 * np.pi * 40.0 * np.arange(40) * stage.control_period)
    trace, carry = _open_loop(stage, current, _frictionless())
    m1, m2 = stage.mode.masses(stage.mass)
    k, c = stage.mode.stiffness(stage.mass), stage.mode.damper(stage.mass)

    def rhs(_, z, force):
        x1, v1, x2, v2 = z
        spring = k * (x1 - x2) + c * (v1 - v2)
        return [v1, (force - spring) / m1, v2, spring / m2]

    z = np.zeros(4)
    x2 = [0.0]
    for i in current:
        sol = integrate.solve_ivp(
            rhs,
            (0.0, stage.control_period),
            z,
            method="Radau",
            rtol=1e-11,
            atol=1e-18,
            args=(stage.force_constant * i,),
        )
        z = sol.y[:, -1]
        x2.append(z[2])
    x2 = np.array(x2)
    scale = np.abs(x2).max()
    assert np.abs(trace[:, _loop.T_X] - x2[:-1]).max() <= 1e-7 * scale
    # the carried state of body 1 and the deflection at the end
    assert carry[_loop.C_X] == pytest.approx(z[0], rel=1e-7, abs=1e-7 * scale)
    assert carry[_loop.C_D] == pytest.approx(z[0] - z[2], rel=1e-6, abs=1e-7 * scale)


@pytest.mark.kernel
def test_static_deflection_under_a_constant_force():
    # constant F on body 1, frictionless: once the mode has rung out both bodies
    # accelerate at F / M and the spring carries m2 F / M: d = m2 F / (M k)
    mode = FlexibleMode(400.0, damping=0.5, mass_ratio=0.4)
    stage = _plain(mode=mode)
    current = np.full(200, 0.1)
    _, carry = _open_loop(stage, current, _frictionless())
    force = stage.force_constant * 0.1
    m2 = 0.4 * stage.mass
    want = m2 * force / (stage.mass * mode.stiffness(stage.mass))
    assert carry[_loop.C_D] == pytest.approx(want, rel=1e-6)
    # and the centre of mass follows F t^2 / (2 M) exactly (ZOH of a double integrator)
    t = current.size * stage.control_period
    x_cm = carry[_loop.C_X] - m2 / stage.mass * carry[_loop.C_D]
    assert x_cm == pytest.approx(force * t**2 / (2 * stage.mass), rel=1e-9)


@pytest.mark.kernel
def test_command_delay_is_a_pure_delay():
    # with the amplifier N periods late the plant's trajectory is the undelayed one
    # shifted by N periods, bit for bit (the plant is at rest before the first command)
    n_delay = 3
    stage = _plain(mode=MODE, hall_pitch=0.03, ripple_amplitude=0.01)
    current = 0.3 * np.sin(2 * np.pi * 30.0 * np.arange(80) * stage.control_period)
    base, _ = _open_loop(stage, current)
    late, _ = _open_loop(stage.replace(command_delay=n_delay), current)
    cols = [_loop.T_X, _loop.T_V, _loop.T_F]
    np.testing.assert_array_equal(late[n_delay:, cols], base[:-n_delay, cols])
    assert not late[: n_delay + 1, _loop.T_X].any()  # at rest until the first command acts
    np.testing.assert_array_equal(late[:, _loop.T_U], current)  # the command as computed


@pytest.mark.kernel
def test_hall_factor_is_six_step_commutation():
    # F = k_A i cos(theta_e - theta_hat), theta_hat the centre of the 60-degree sector:
    # cos(((theta mod pi/3) - pi/6)), between cos(30 deg) and 1, period pitch / 6
    pitch = 0.024
    x = np.linspace(-0.05, 0.05, 2001)
    theta = 2 * np.pi * x / pitch
    want = np.cos(np.mod(theta, np.pi / 3) - np.pi / 6)
    got = np.array([_loop.hall_factor(t) for t in theta])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert got.min() >= math.cos(math.pi / 6) - 1e-12 and got.max() <= 1.0
    shifted = np.array([_loop.hall_factor(t) for t in 2 * np.pi * (x + pitch / 6) / pitch])
    np.testing.assert_allclose(shifted, got, rtol=0, atol=1e-9)
    # the sector centre gives the full force, its edge cos(30 deg)
    assert _loop.hall_factor(math.pi / 6) == 1.0
    assert _loop.hall_factor(math.pi / 3 * (1 - 1e-12)) == pytest.approx(math.cos(math.pi / 6))


@pytest.mark.kernel
def test_hall_ripple_scales_the_force_on_a_rigid_slider():
    # frictionless rigid slider at rest at x0, one substep: the velocity after it is
    # dt k_A i h(x0) / m (semi-implicit Euler's first step), h the six-step factor
    pitch = 0.03
    for x0, h in [(pitch / 12, 1.0), (pitch / 6 * 0.999999, math.cos(math.pi / 6))]:
        stage = _plain(hall_pitch=pitch, sensor_rate=25_000.0, control_rate=25_000.0)
        _, carry = _open_loop(stage, np.array([0.5]), _frictionless(), x0=x0)
        dt = 1 / stage.sensor_rate
        want = dt * stage.force_constant * 0.5 * h / stage.mass
        assert carry[_loop.C_V] == pytest.approx(want, rel=1e-5)


@pytest.mark.kernel
def test_sticking_keeps_body_one_exactly_at_rest_while_body_two_rings():
    # Karnopp friction on body 1: after a push it stops and sticks (v1 = 0, x1 fixed bit
    # for bit); body 2 swings on the clamped spring, the damped oscillator of closed form
    # d(t) = exp(-s t) (d0 cos(wd t) + (d0' + s d0) / wd sin(wd t)), s = c / (2 m2)
    mode = FlexibleMode(200.0, damping=0.02, mass_ratio=0.2)
    stage = _plain(mode=mode, friction=Stribeck(0.2, 0.25, 1e-4, viscous_coefficient=2.0))
    f = stage.friction
    sp = stage.pack()
    friction = (f.code, f.pack(), f.initial_state())
    carry = _loop.loop_init(sp, 0.0)
    trace = np.zeros((1, _loop.N_TRACE))
    pushes = np.concatenate([np.full(5, 0.2), np.zeros(120)])
    rng = np.random.default_rng(0)
    stuck = []
    for i in pushes:
        _loop.open_loop(sp, friction, np.array([i]), rng, trace, carry)
        stuck.append(carry[[_loop.C_X, _loop.C_V, _loop.C_D, _loop.C_VD]].copy())
    stuck = np.array(stuck)
    rest = np.flatnonzero(stuck[:, 1] == 0.0)
    assert rest.size and rest[0] < 80  # it stopped
    first = rest[0]
    # the first stuck stretch (body 2's swing may later pull body 1 loose: k d > Fs)
    moving = np.flatnonzero(stuck[first:, 1] != 0.0)
    after = stuck[first : first + (moving[0] if moving.size else len(stuck))]
    assert len(after) >= 10
    assert (after[:, 0] == after[0, 0]).all()  # x1 fixed bit for bit, not creeping
    # body 2 rings at the clamped frequency sqrt(k / m2), not the free-free one
    k, c = mode.stiffness(stage.mass), mode.damper(stage.mass)
    m2 = 0.2 * stage.mass
    s = c / (2 * m2)
    wd = math.sqrt(k / m2 - s**2)
    t = np.arange(after.shape[0]) * stage.control_period
    d0, v0 = after[0, 2], after[0, 3]
    want = np.exp(-s * t) * (d0 * np.cos(wd * t) + (v0 + s * d0) / wd * np.sin(wd * t))
    assert np.abs(after[:, 2] - want).max() <= 1e-9 * np.abs(want).max()
    assert np.abs(want).max() > 1e-9  # there is a swing to check


@pytest.mark.kernel
@pytest.mark.parametrize("friction", ["lugre", "stribeck"])
def test_loop_with_mode_delay_and_hall_equals_numpy_twin(friction):
    # tests/naive.py's loop (absolute coordinates, its own scipy expm, its own delay line
    # and Hall factor): the compiled loop agrees to rounding; a 1 µm Hall sector makes the
    # 2 µm sine cross sector edges
    mode = FlexibleMode(400.0, damping=0.05, mass_ratio=0.2)
    changes = dict(mode=mode, command_delay=2, hall_pitch=6e-6)
    if friction == "lugre":
        plant, twin_friction = _lugre_stage(**changes), naive.LuGreTwin(**LUGRE)
    else:
        model = Stribeck(0.2, 0.25, 1e-4, viscous_coefficient=2.0)
        plant = _lugre_stage(friction=model, substeps=4, **changes)
        twin_friction = naive.StribeckTwin(0.2, 0.25, 1e-4, sigma2=2.0)
    nominal = plant.replace(mode=None, command_delay=0, hall_pitch=0.0)
    pid = PID.for_stage(nominal, 30.0)
    obs = KalmanFrictionObserver.paper(nominal) if friction == "lugre" else None
    traj = sine(2e-6, 1.0, 0.12, plant.control_rate)
    res = simulate(plant, traj, pid, obs, seed=4)
    ref = reference_at_control_rate(traj, plant.control_rate)
    twin = naive.closed_loop(plant, ref, pid, obs, twin_friction, 4)
    got = naive.recorded(res)
    scale = np.abs(twin).max(axis=0)
    scale[scale == 0] = 1.0
    assert res.stable
    assert (np.abs(got - twin).max(axis=0) / scale).max() < 1e-9


def test_chunked_flexible_run_is_the_single_run_bit_for_bit():
    # the mode's deflection, the command delay line and its head are carried across
    # chunks with the rest of the loop's state (docs/simulation.md, long runs)
    from nanostage.sim import simulate_to

    nominal = Stage.default()
    plant = nominal.replace(mode=MODE, command_delay=3, hall_pitch=0.032)
    ref = sine(2e-6, 1.0, 0.1, plant.control_rate)
    pid = PID.for_stage(nominal, 40.0)
    whole = simulate(plant, ref, pid, seed=2)
    chunks = []
    simulate_to(chunks.append, plant, ref, pid, seed=2, chunk_samples=97)
    for name in ("position", "velocity", "current", "friction", "measured_position"):
        got = np.concatenate([c[name] for c in chunks])
        assert np.array_equal(got, getattr(whole, name)), name
