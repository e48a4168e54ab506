"""The linear loop analysis (nanostage.analysis): its parts against the compiled kernels and
closed forms, its margins against the closed loop's poles, and its responses against the
simulated loop (nanostage.sim.simulate)."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from nanostage import KalmanFrictionObserver, Stage, simulate
from nanostage.analysis import (
    analyze,
    analyze_loop,
    compensator_system,
    continuous_plant,
    discrete_plant,
    kalman_gain,
    linear_kinds,
    loop_systems,
    pid_system,
)
from nanostage.compensators import (
    DisturbanceObserver,
    ExtendedStateObserver,
    ModelFeedforward,
    registered,
)
from nanostage.control import PID, _kernels, pid_init
from nanostage.friction import Coulomb
from nanostage.mode import FlexibleMode
from nanostage.trajectory import Trajectory

T_DEFAULT = Stage.default().control_period


@pytest.fixture(scope="module")
def stage():
    return Stage.default()


@pytest.fixture(scope="module")
def pid(stage):
    return PID.for_stage(stage, 80.0)


# -- parts --------------------------------------------------------------------------------
def test_pid_system_is_the_compiled_step(pid):
    """Impulse response of pid_system against the kernel's pid_step (the loop's PID)."""
    T = T_DEFAULT
    n = 40
    p, s = pid.pack(T), pid_init()
    kernel = np.array(
        [_kernels.pid_step(p, s, 1.0 if k == 0 else 0.0, 0.0, 1e30) for k in range(n)]
    )
    pulse = np.zeros(n)
    pulse[0] = 1.0
    h = ct.forced_response(pid_system(pid, T), T=np.arange(n) * T, U=pulse).outputs
    np.testing.assert_allclose(np.ravel(h), kernel, rtol=1e-9, atol=1e-9 * abs(kernel).max())


def test_mode_plant_is_the_stage_transfer_function_and_its_poles_the_closed_form():
    """continuous_plant (built from the physics here) against Stage.force_to_position
    (the plant helper's X2/F), and its poles against s = -zeta w +- j w sqrt(1 - zeta^2)."""
    mode = FlexibleMode(frequency=250.0, damping=0.02, mass_ratio=0.2)
    stage = Stage.default().replace(mode=mode)
    P = continuous_plant(stage)[0, 1]
    num, den = stage.force_to_position()
    f = np.logspace(0, 3.3, 50)
    s = 2j * np.pi * f
    np.testing.assert_allclose(np.ravel(P(s)), np.polyval(num, s) / np.polyval(den, s), rtol=1e-9)
    w = 2 * np.pi * 250.0
    flexible = [p for p in ct.poles(P) if abs(p) > 1.0]
    expected = -0.02 * w + 1j * w * math.sqrt(1 - 0.02**2)
    assert min(abs(p - expected) for p in flexible) < 1e-9 * w


def test_mode_plant_sampled_by_python_control_is_the_kernels_zoh_table():
    """control.c2d of continuous_plant, in the kernel's coordinates (x1, v1, d = x1 - x2,
    d'), against FlexibleMode.zoh (the kernel's table, scipy expm): the rows of the x1
    increment, v1, d, d' against v1, d, d' and the force on body 1."""
    mode = FlexibleMode(frequency=300.0, damping=0.05, mass_ratio=0.3)
    stage = Stage.default().replace(mode=mode)
    dt = 1.0 / stage.sensor_rate
    P = continuous_plant(stage)
    M = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [1, 0, -1, 0], [0, 1, 0, -1]], dtype=float)
    # z = M x with x = (x1, v1, x2, v2); the force input is the plant's second
    A = M @ P.A @ np.linalg.inv(M)
    b = M @ P.B[:, 1:2]
    d = ct.c2d(ct.ss(A, b, np.eye(4), np.zeros((4, 1))), dt, method="zoh")
    free, _ = mode.zoh(stage.mass, dt)
    np.testing.assert_allclose(free[:, :3], d.A[:, 1:4], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(free[:, 3], d.B[:, 0], rtol=1e-9, atol=1e-18)


def test_discrete_plant_is_the_zoh_of_the_continuous_one_with_the_loop_delays():
    """ZOH step invariance (scipy.signal.cont2discrete's property): a unit current step
    held from k = 0 gives the continuous step response, k_A t^2 / (2 m), at the instants
    the loop samples, kT - D, after the command delay."""
    stage = Stage.default().replace(measurement_delay=3, command_delay=2)
    P = discrete_plant(stage)[0, 0]
    T = stage.control_period
    n = 12
    _, y = ct.step_response(P, T=np.arange(n) * T)
    D = 3 / stage.sensor_rate
    t = np.arange(n) * T - D - 2 * T
    ka, m = stage.force_constant, stage.mass
    yc = np.where(t > 0, ka * t**2 / (2 * m), 0.0)
    np.testing.assert_allclose(np.ravel(y), yc, rtol=1e-9, atol=1e-20)


def test_kalman_gain_solves_the_dare_with_scipy(stage):
    """The stationary gain (the observer's doubling) against scipy.linalg.solve_discrete_are
    in coordinates scaled by the stationary standard deviations."""
    from scipy.linalg import solve_discrete_are

    from nanostage.compensators.kalman_model import stationary_prior

    obs = KalmanFrictionObserver.paper(stage)
    for factor in (1.0, 401.0):
        K = kalman_gain(obs, obs.R * factor)
        Fs, _, Qs, _, d = obs.packed()
        Rs = obs.R * factor / d[0] ** 2
        # scale by sqrt(diag P) of a first solution, as steady_state_gain does
        H = np.array([[1.0], [0.0], [0.0], [0.0]])
        P0 = stationary_prior(Fs, Qs, Rs, 1e-12)
        sc = np.sqrt(np.diag(P0))
        P = solve_discrete_are(
            (Fs * sc[None, :] / sc[:, None]).T,
            H,
            Qs / np.outer(sc, sc),
            np.array([[Rs / sc[0] ** 2]]),
        )
        P = P * np.outer(sc, sc)
        K_dare = P[:, 0] / (P[0, 0] + Rs) * d / d[0]
        np.testing.assert_allclose(K[:3], K_dare[:3], rtol=1e-6)


# -- margins against poles ----------------------------------------------------------------
def test_default_pid_meets_its_design_rule(stage, pid):
    """PID.for_stage designs 80 Hz and 45 degrees on a continuous model (delay + T/2 for
    the ZOH); the sampled loop is within 1 Hz and 1 degree of it."""
    loop = analyze_loop(stage, pid)
    assert loop.stable
    assert loop.crossover_hz == pytest.approx(80.0, abs=1.0)
    assert loop.phase_margin_deg == pytest.approx(45.0, abs=1.0)
    # |S| >= 1 / (2 sin(PM / 2)) near the crossover (Skogestad & Postlethwaite, eq. 2.42)
    assert loop.peak_sensitivity >= 1 / (2 * math.sin(math.radians(loop.phase_margin_deg) / 2))
    # the disk lies inside the classical margins (Seiler, Packard & Gahinet 2020)
    assert loop.disk_phase_margin_deg <= loop.phase_margin_deg + 1e-6
    assert loop.disk_gain_margin_db <= loop.gain_margin_db + 1e-6


@pytest.mark.parametrize("observer", [False, True])
def test_gain_margin_puts_a_closed_loop_pole_on_the_unit_circle(stage, pid, observer):
    """control.stability_margins' upper gain margin against the poles: the PID scaled by it
    is marginally stable (pole radius 1), 2 % less stable, 2 % more unstable."""
    comp = KalmanFrictionObserver.paper(stage) if observer else None
    loop = analyze_loop(stage, pid, comp)
    g = 10 ** (loop.gain_margin_db / 20)

    def radius(factor):
        scaled = PID(
            kp=pid.kp * factor,
            ki=pid.ki * factor,
            kd=pid.kd * factor,
            derivative_cutoff_hz=pid.derivative_cutoff_hz,
        )
        poles = ct.poles(loop_systems(stage, scaled, comp).closed_loop)
        return max(abs(p) for p in poles if abs(p - 1) > 1e-6)

    assert radius(0.98 * g) < 1.0 < radius(1.02 * g)


def test_closed_loop_poles_match_the_hand_built_sliding_map(stage, pid):
    """The interconnection's poles against studies.constant_r.sliding_loop_poles, the loop
    written out by hand as a one-period state map (friction slope 0)."""
    from nanostage.studies.constant_r.sliding_stability import sliding_loop_poles

    obs = KalmanFrictionObserver.paper(stage)
    for comp in (None, obs):
        ours = np.asarray(ct.poles(loop_systems(stage, pid, comp).closed_loop))
        theirs = sliding_loop_poles(stage, pid, comp)
        # the hand-built map carries extra states (delay line, e_prev) with poles at 0
        for p in ours[np.abs(ours) > 1e-6]:
            assert np.min(np.abs(theirs - p)) < 1e-6


def test_default_80hz_pid_on_stages_with_a_mode():
    """The issue's finding (issue 10): the 80 Hz PID is unstable with a 20 % mass mode at
    150 and 250 Hz and barely stable at 400 Hz (peak |S| above 2)."""
    pid = PID.for_stage(Stage.default(), 80.0)
    verdict = {}
    for f in (150.0, 250.0, 400.0):
        stage = Stage.default().replace(mode=FlexibleMode(f, 0.02, 0.2))
        loop = analyze_loop(stage, pid)
        verdict[f] = (loop.stable, loop.peak_sensitivity)
    assert not verdict[150.0][0] and not verdict[250.0][0]
    assert verdict[400.0][0] and verdict[400.0][1] > 2.0


def test_results_are_named_and_json_ready(stage, pid):
    import json

    result = analyze(stage, pid, KalmanFrictionObserver.paper(stage, adaptive=True))
    assert result.labels[0] == "pid" and len(result.labels) == 4
    data = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    for metrics in data["loops"].values():
        assert list(metrics)[:6] == list(data["metrics"])
    # a higher R at speed lowers the observer's bandwidth (the paper's adaptive law)
    bw = [result[label].observer_bandwidth_hz for label in result.labels[1:]]
    assert bw[0] > bw[1] > bw[2]


# -- linear forms of the compensators -----------------------------------------------------
def test_every_registered_kind_has_a_linear_form():
    assert linear_kinds() == tuple(registered())


@pytest.mark.parametrize("kind", ["dob", "eso"])
def test_linear_form_is_the_compiled_observer_step(stage, kind):
    """compensator_system of the DOB and the ESO against their kernel
    (compensators._kernels.linear.linear_step, the loop's step) on random (u, y) inputs:
    python-control's forced response of the 2-input system is the kernel's output."""
    from nanostage.compensators import _kernels as ck

    comp = registered()[kind].for_stage(stage)
    code, p, s = comp.pack(0.0)
    rng = np.random.default_rng(3)
    n = 200
    u = rng.normal(size=n)
    y = 1e-7 * rng.normal(size=n)
    out = np.zeros(ck.N_OUT)
    # the kernel reads the command of the previous period: u_{k-1} at step k
    u_prev = np.concatenate(([0.0], u[:-1]))
    kernel = np.array([ck.step(code, p, s, u_prev[k], y[k], 0.0, 0.0, out) for k in range(n)])
    sys = compensator_system(comp)
    t = np.arange(n) * comp.period
    got = np.ravel(ct.forced_response(sys, T=t, U=np.vstack((u, y))).outputs)
    np.testing.assert_allclose(got, kernel, rtol=1e-7, atol=1e-9 * abs(kernel).max())


def test_dob_linear_form_is_its_binomial_q_filter(stage):
    """The DOB's command path is the ZOH equivalent of Q(s) = 1 / (tau s + 1)^n
    (python-control c2d of the closed form; the kernel reads u_{k-1}, the ZOH
    equivalent's own one-period lag); its position path is z times the ZOH of
    -m s^2 Q(s) / k_A (the class docstring's discretisation); its poles the n-fold
    exp(-T / tau)."""
    dob = DisturbanceObserver.for_stage(stage)
    T, tau, n = dob.period, dob.time_constant, dob.order
    s = ct.tf("s")
    Q = 1 / (tau * s + 1) ** n
    f = np.array([1.0, 30.0, 300.0, 2000.0])
    z = np.exp(2j * np.pi * f * T)
    sys = compensator_system(dob)
    q_zoh = np.asarray(ct.c2d(Q, T, "zoh")(z))
    # u_ff / u = (k_A Q) / k_A
    np.testing.assert_allclose(np.asarray(sys[0, 0](z)), q_zoh, rtol=1e-6)
    inv = np.asarray(ct.c2d(-dob.mass * s**2 * Q, T, "zoh")(z))
    np.testing.assert_allclose(np.asarray(sys[0, 1](z)), z * inv / dob.force_constant, rtol=1e-6)
    # an n-fold pole: compare the characteristic polynomials (the roots of a multiple
    # pole are ill-conditioned)
    np.testing.assert_allclose(np.poly(sys.A), np.poly(np.full(n, math.exp(-T / tau))), atol=1e-9)


def test_eso_linear_form_has_the_bandwidth_parameterised_poles(stage):
    """The ESO's error dynamics have the triple eigenvalue beta = exp(-omega_o T) (Gao
    2003, discretised); python-control's acker on the dual system places the same gain;
    and the low-frequency map y -> u_ff is the nominal inverse plant, -m s^2 / k_A
    (m dv/dt = k_A i - F read for F)."""
    eso = ExtendedStateObserver.for_stage(stage)
    sys = compensator_system(eso)
    beta = eso.design_pole
    np.testing.assert_allclose(np.poly(sys.A), np.poly(np.full(3, beta)), atol=1e-9)
    phi, _ = eso.model()
    h = np.array([[1.0, 0.0, 0.0]])
    # dual system: eig(Phi' - (H Phi)' K) placed, L = K' (the current-form observer
    # (I - L H) Phi = Phi - L (H Phi))
    L = np.ravel(ct.acker(phi.T, (h @ phi).T, np.full(3, beta)))
    np.testing.assert_allclose(eso.gain(), L, rtol=1e-6)
    # ESO error dynamics (I - L H) Phi: its characteristic polynomial (z - beta)^3
    IKH = np.eye(3) - np.outer(eso.gain(), h[0])
    np.testing.assert_allclose(np.poly(IKH @ phi), np.poly(np.full(3, beta)), atol=1e-9)
    f = 0.2
    w = 2 * np.pi * f
    got = complex(sys[0, 1](np.exp(1j * w * eso.period)))
    # F = k_A i - m s^2 y: the position path -m s^2 / k_A at s = j w
    expected = eso.mass * w**2 / eso.force_constant
    assert got.real == pytest.approx(expected, rel=1e-3)


def test_model_feedforward_is_outside_the_loop(stage, pid):
    """The model feedforward reads the reference only: its kernel at v_ref = a_ref = 0
    returns 0 for any (u, y) (LuGre at rest from a zero bristle state), its linear form is
    the zero map and its loop is the PID's, margin for margin."""
    from nanostage.compensators import _kernels as ck

    ff = ModelFeedforward.for_stage(stage)
    code, p, s = ff.pack(0.0)
    out = np.zeros(ck.N_OUT)
    rng = np.random.default_rng(1)
    values = [
        ck.step(code, p, s, rng.normal(), 1e-6 * rng.normal(), 0.0, 0.0, out) for _ in range(50)
    ]
    assert np.all(np.asarray(values) == 0.0)
    assert np.all(np.asarray(compensator_system(ff).D) == 0.0)
    result = analyze(stage, pid, ff)
    a, b = result["pid"], result["pid+feedforward"]
    for key in ("crossover_hz", "phase_margin_deg", "disk_margin", "peak_sensitivity"):
        assert getattr(b, key) == pytest.approx(getattr(a, key), rel=1e-12)


def test_kalman_variants_freeze_at_their_nominal_r(stage, pid):
    """Mehra and Sage-Husa at their prior R: the physical tuning is the paper's Q and R
    times one factor, and the DARE's gain is invariant to a common scale of Q and R, so
    their loops are the paper's; feedforward + Kalman is its Kalman's loop; the
    reference-scaled R frozen at a speed is the velocity-scaled one at that speed (one
    law, R (1 + (v / v_ref)^2))."""
    kinds = ("kalman-mehra", "kalman-sage-husa", "feedforward+kalman")
    comps = [registered()[k].for_stage(stage) for k in kinds]
    paper_kf = KalmanFrictionObserver.paper(stage)
    result = analyze(stage, pid, [paper_kf, *comps])
    for kind in kinds:
        np.testing.assert_allclose(
            result[f"pid+{kind}"].loop_gain, result["pid+kf"].loop_gain, rtol=1e-6
        )
    for comp in comps[:2]:
        # the adaptive law frozen: the same gain as the constant-R observer at its R
        same = KalmanFrictionObserver(comp.mass, comp.force_constant, comp.period, comp.Q, comp.R)
        np.testing.assert_allclose(kalman_gain(comp, comp.R), kalman_gain(same, same.R))
    ref = registered()["kalman-reference"].for_stage(stage)
    vel = KalmanFrictionObserver.paper(stage, adaptive=True)
    both = analyze(stage, pid, [ref, vel], speeds=(4e-4,))
    np.testing.assert_allclose(
        both["pid+kalman-reference @ 0.4 mm/s"].loop_gain,
        both["pid+kf-adaptive @ 0.4 mm/s"].loop_gain,
        rtol=1e-9,
    )


# -- against the simulated loop -----------------------------------------------------------
def _quiet(stage: Stage, **changes) -> Stage:
    """No friction (Coulomb 1e-300 N: the static kernel with nothing to stick on), no noise,
    no quantisation; 10 substeps, so that the kernel's semi-implicit Euler step (its
    position leads the exact ZOH by half a substep, 0.06 degrees at 80 Hz here) is small."""
    return stage.replace(
        friction=Coulomb(coulomb_force=1e-300),
        sensor_noise=0.0,
        sensor_resolution=0.0,
        force_noise=0.0,
        dac_bits=0,
        substeps=10,
        **changes,
    )


def _trajectory(fn, duration: float, rate: float) -> Trajectory:
    n = round(duration * rate) + 1
    t = np.arange(n) / rate

    def evaluate(tt):
        x, v = fn(tt)
        zero = np.zeros_like(tt)
        return x, v, zero, zero

    x, v, a, j = evaluate(t)
    return Trajectory(t, x, v, a, j, duration, rate, evaluator=evaluate)


def _phasor(t: np.ndarray, signal: np.ndarray, f: float) -> complex:
    """Complex amplitude at f by least squares on [1, t, cos, sin] (the offset and the
    slope take up what is left of a transient)."""
    w = 2 * np.pi * f
    M = np.column_stack([np.ones_like(t), t - t[0], np.cos(w * t), np.sin(w * t)])
    c = np.linalg.lstsq(M, signal, rcond=None)[0]
    return complex(c[2], -c[3])


FREQUENCIES_HZ = (10.0, 30.0, 80.0, 120.0, 250.0, 600.0)
SETTLE_S = 0.3


def _db_deg(ratio: complex) -> tuple[float, float]:
    return 20 * math.log10(abs(ratio)), math.degrees(math.atan2(ratio.imag, ratio.real))


@pytest.mark.parametrize(
    ("observer", "mode_hz", "command_delay"),
    [
        ("none", None, 0),
        ("kalman", None, 0),
        ("kalman", 250.0, 1),
        ("dob", None, 0),
        ("eso", None, 0),
    ],
)
def test_sensitivity_and_process_sensitivity_match_the_simulated_loop(
    stage, observer, mode_hz, command_delay
):
    """|S| and |PS| within 0.5 dB and 3 degrees at 6 frequencies, from the compiled loop.

    PS: the plant's position-dependent force ripple ``A sin(2 pi x / p)`` at constant
    speed ``v`` is a sinusoidal force at ``v / p`` on the driven body (the coupling through
    the ripple's own slope is second order in A). The measured position over the force,
    both from the trace, is ``P_dt(e^{j w dt}) e^{-j w D} S`` (the force held over each
    substep ``dt``: LoopAnalysis.force_sensitivity) with ``P_dt`` python-control's ZOH of
    the open-loop force channel: the measured over the predicted ratio is the measured
    over the analysed S as well.
    S as E/R: the reference to error of a small sine, equal to S for the PID alone; with
    the observer E/R is its own closed-loop map (reference_to_error), checked the same way.
    The third case has a 250 Hz mode (the kernel's exact two-body ZOH) and one period of
    command delay; the last two are the DOB and the ESO (their registered linear forms).
    """
    mode = None if mode_hz is None else FlexibleMode(mode_hz, damping=0.02, mass_ratio=0.2)
    plant = _quiet(stage, mode=mode, command_delay=command_delay)
    # on the stage with a mode, the PID its mode rule allows (22 Hz): the loop the
    # analysis calls stable
    pid = PID.for_stage(plant, min(80.0, 0.99 * PID.max_bandwidth_hz(plant)))
    comp = None if observer == "none" else registered()[observer].for_stage(plant)
    if observer == "kalman":
        comp = KalmanFrictionObserver.paper(plant)
    loop = analyze_loop(plant, pid, comp)
    rate = plant.control_rate
    dt = 1.0 / (plant.sensor_rate * plant.substeps)
    v, A = 1e-3, 1e-2
    for f in FREQUENCIES_HZ:
        duration = SETTLE_S + max(0.1, 3.0 / f)
        ripple = plant.replace(ripple_amplitude=A, ripple_period=v / f)
        run = simulate(ripple, _trajectory(lambda t: (v * t, v + 0 * t), duration, rate), pid, comp)
        w = run.t >= SETTLE_S
        force = A * np.sin(2 * np.pi * run.position / (v / f))
        ps = -_phasor(run.t[w], run.error[w], f) / _phasor(run.t[w], force[w], f)
        expected = complex(loop.force_sensitivity(f, hold=dt)[0])
        db, deg = _db_deg(ps / expected)
        assert abs(db) < 0.5 and abs(deg) < 3.0, (f, db, deg)

        amp = 1e-7
        sine = _trajectory(
            lambda t, f=f, amp=amp: (
                amp * np.sin(2 * np.pi * f * t),
                amp * 2 * np.pi * f * np.cos(2 * np.pi * f * t),
            ),
            duration,
            rate,
        )
        run = simulate(plant, sine, pid, comp)
        w = run.t >= SETTLE_S
        er = _phasor(run.t[w], run.error[w], f) / _phasor(run.t[w], run.reference[w], f)
        name = "sensitivity" if comp is None else "reference_to_error"
        db, deg = _db_deg(er / complex(loop.response(name, f)[0]))
        assert abs(db) < 0.5 and abs(deg) < 3.0, (f, db, deg)


def test_frozen_gain_of_the_velocity_scaled_observer_matches_the_loop_at_speed(stage):
    """The frozen-gain family: at a constant 1 mm/s the velocity-scaled R is R (1 + (v /
    v_ref)^2) = 2501 R, and the simulated loop's force response (the ripple method of the
    test above) is that of the stationary filter at that R, within 0.5 dB and 3 degrees;
    the constant-R loop's is 6 dB and 66 degrees away at 10 Hz."""
    plant = _quiet(stage)
    pid = PID.for_stage(plant, 80.0)
    comp = KalmanFrictionObserver.paper(plant, adaptive=True)
    v, A = 1e-3, 1e-2
    frozen = analyze_loop(plant, pid, comp, speed=v)
    constant = analyze_loop(plant, pid, KalmanFrictionObserver.paper(plant))
    dt = 1.0 / (plant.sensor_rate * plant.substeps)
    for f in (10.0, 30.0, 120.0):
        duration = SETTLE_S + max(0.1, 3.0 / f)
        ripple = plant.replace(ripple_amplitude=A, ripple_period=v / f)
        ramp = _trajectory(lambda t: (v * t, v + 0 * t), duration, plant.control_rate)
        run = simulate(ripple, ramp, pid, comp)
        w = run.t >= SETTLE_S
        force = A * np.sin(2 * np.pi * run.position / (v / f))
        ps = -_phasor(run.t[w], run.error[w], f) / _phasor(run.t[w], force[w], f)
        db, deg = _db_deg(ps / complex(frozen.force_sensitivity(f, hold=dt)[0]))
        assert abs(db) < 0.5 and abs(deg) < 3.0, (f, db, deg)
        if f == 10.0:
            db, deg = _db_deg(ps / complex(constant.force_sensitivity(f, hold=dt)[0]))
            assert abs(db) > 3.0 and abs(deg) > 30.0


def test_frozen_gain_of_the_reference_scaled_observer_is_the_loop_on_a_ramp(stage):
    """The reference-scaled R on a ramp at 1 mm/s is R (1 + (v / v_ref)^2) = 2501 R at
    every step (the reference speed is exact): the simulated loop's force response (the
    ripple method) is the frozen-gain loop's at that speed within 0.5 dB and 3 degrees,
    and the nominal-R loop's is more than 3 dB and 30 degrees away at 10 Hz."""
    plant = _quiet(stage)
    pid = PID.for_stage(plant, 80.0)
    comp = registered()["kalman-reference"].for_stage(plant)
    v, A = 1e-3, 1e-2
    frozen = analyze_loop(plant, pid, comp, speed=v)
    at_rest = analyze_loop(plant, pid, comp, speed=0.0)
    dt = 1.0 / (plant.sensor_rate * plant.substeps)
    for f in (10.0, 30.0):
        duration = SETTLE_S + max(0.1, 3.0 / f)
        ripple = plant.replace(ripple_amplitude=A, ripple_period=v / f)
        ramp = _trajectory(lambda t: (v * t, v + 0 * t), duration, plant.control_rate)
        run = simulate(ripple, ramp, pid, comp)
        w = run.t >= SETTLE_S
        force = A * np.sin(2 * np.pi * run.position / (v / f))
        ps = -_phasor(run.t[w], run.error[w], f) / _phasor(run.t[w], force[w], f)
        db, deg = _db_deg(ps / complex(frozen.force_sensitivity(f, hold=dt)[0]))
        assert abs(db) < 0.5 and abs(deg) < 3.0, (f, db, deg)
        if f == 10.0:
            # the loop at the nominal R (speed 0) is far from it: the check discriminates
            db, deg = _db_deg(ps / complex(at_rest.force_sensitivity(f, hold=dt)[0]))
            assert abs(db) > 3.0 and abs(deg) > 30.0


# -- command line -------------------------------------------------------------------------
def test_analyze_writes_the_metrics_of_each_loop_and_the_figures(tmp_path, capsys):
    import json

    from nanostage.cli import main

    out = tmp_path / "analysis"
    assert main(["analyze", "--out", str(out)]) == 0
    data = json.loads((out / "analysis.json").read_text())
    keys = (
        "crossover_hz",
        "gain_margin_db",
        "phase_margin_deg",
        "disk_margin",
        "peak_sensitivity",
        "peak_complementary",
    )
    assert set(data["loops"]) == {"pid", "pid+kf"}
    for loop in data["loops"].values():
        assert all(isinstance(loop[k], float) for k in keys)
    for stem in ("bode", "sensitivity", "nyquist", "process_sensitivity"):
        assert (out / f"analysis_{stem}.png").stat().st_size > 1000
    assert "pid+kf" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--speeds-mm-s", "-1"], "--speeds-mm-s"),
        (["--bandwidth-hz", "1e6"], "--bandwidth-hz"),
        (["--observer", "bogus"], "--observer"),
        (["--compensator", "pid"], "--compensator"),
    ],
)
def test_analyze_refuses_bad_input_in_one_line(tmp_path, capsys, argv, needle):
    from nanostage.cli import main

    out = tmp_path / "never"
    assert main(["analyze", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not out.exists()


# -- the reproduce section ----------------------------------------------------------------
def test_loop_analysis_is_a_study_of_reproduce_with_its_section(tmp_path, stage):
    from nanostage.studies._study import Setup
    from nanostage.studies.loop_analysis import LoopAnalysisStudy
    from nanostage.studies.suite import STUDIES

    assert any(isinstance(study, LoopAnalysisStudy) for study in STUDIES)
    result = LoopAnalysisStudy().run(Setup(stage=stage))
    summary = result.summary()["loop_analysis"]
    assert list(summary) == ["pid", "pid+kf", "pid+kf-adaptive @ 0.4 mm/s"]
    # the study's PID is the 80 Hz PID.for_stage: its crossover within 1 Hz
    assert summary["pid"]["crossover_hz"] == pytest.approx(80.0, abs=1.0)
    section = result.save(tmp_path)
    assert section.title == "Loop analysis" and len(section.figures) == 4
    assert "pid+kf-adaptive @ 0.4 mm/s" in section.body
    assert (tmp_path / "analysis.json").is_file()


def test_analyze_takes_any_compensator_kind(tmp_path, capsys):
    """``--compensator dob``: the loops ``pid`` and ``pid+dob`` in analysis.json, the DOB's
    margins those of analyze_loop on the default stage (the CLI adds nothing)."""
    import json

    from nanostage.cli import main

    out = tmp_path / "dob"
    assert main(["analyze", "--compensator", "dob", "--out", str(out)]) == 0
    data = json.loads((out / "analysis.json").read_text())
    assert list(data["loops"]) == ["pid", "pid+dob"]
    stage = Stage.default()
    pid = PID.for_stage(stage, 80.0)
    expected = analyze_loop(stage, pid, DisturbanceObserver.for_stage(stage))
    got = data["loops"]["pid+dob"]
    assert got["phase_margin_deg"] == pytest.approx(expected.phase_margin_deg, rel=1e-9)
    assert got["disk_margin"] == pytest.approx(expected.disk_margin, rel=1e-9)
    assert "pid+dob" in capsys.readouterr().out
