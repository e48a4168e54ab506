"""The constant-R study: its table, the conclusions docs/calibration.md draws from it, and
the linearised sliding loop against closed forms (separation principle, scipy transfer
functions) and against the simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from nanostage import PID, KalmanFrictionObserver, Stage, VelocityScaledR, simulate
from nanostage.friction import GMS
from nanostage.studies import Controller
from nanostage.studies.constant_r import (
    FIGURE_NAME,
    Condition,
    constant_r_study,
    critical_negative_slope,
    cruise_move,
    cruise_window,
    default_conditions,
    friction_slope,
    sliding_loop_poles,
    stribeck_at_cruise,
)
from nanostage.studies.constant_r.figures import study_html

CONTROLLERS = tuple(Controller)

# 1.5 mm instead of 2 mm: 1.45 s of cruise, about 0.04 s per run
DISTANCE = 1.5e-3
TELLING = "Stribeck at cruise, PID 30 Hz"
ROW_KEYS = {
    "limit_cycle",
    "condition",
    "justification",
    "controller",
    "bandwidth_hz",
    "cruise_rms_nm",
    "cruise_ac_rms_nm",
    "cruise_pp_nm",
    "frequency_hz",
    "min_velocity_ratio",
    "nrmse_percent",
    "stable",
    "reason",
}


@pytest.fixture(scope="module")
def study():
    return constant_r_study(distance=DISTANCE)


def test_rows_hold_every_condition_and_controller(study):
    rows = study.rows()
    assert len(rows) == len(default_conditions()) * len(CONTROLLERS) == 24
    assert all(set(r) == ROW_KEYS for r in rows)
    assert [r["controller"] for r in rows[:3]] == list(CONTROLLERS)
    assert all(r["justification"] for r in rows)
    # no run diverges: the oscillations are limit cycles, not runaways
    assert all(r["stable"] for r in rows)
    assert study.telling == TELLING
    assert set(study.kept) == set(CONTROLLERS)
    assert study.kept_cruise.shape == study.kept["pid"].t.shape
    # the cruise window of the 1.5 mm move: (1.5 - 0.924) mm / 0.4 mm/s = 1.44 s at v_max,
    # plus the last and first sqrt(2 0.05 v_max / j_max) = 0.365 s of the ramps
    cruise_s = study.kept_cruise.sum() / Stage.default().control_rate
    assert cruise_s == pytest.approx(1.44 + 2 * 0.365, abs=0.01)


def test_default_stage_constant_and_adaptive_r_agree(study):
    # measured 1.02 (0.33 nm vs 0.32 nm); the observer bandwidths differ 29 Hz vs 11 Hz
    assert 1 / 1.5 < study.ratio("default") < 1.5
    assert study.outcome("default", "pid+kf").cruise_pp_nm < 5.0  # measured 1.3 nm


def test_noise_observer_gain_pid_bandwidth_and_ripple_stay_within_2x(study):
    # measured (cruise rms, constant / adaptive): 1.00, 1.04, 0.94, 1.53, 1.01
    for label in (
        "noisy sensor",
        "fast observer + noise",
        "PID 30 Hz",
        "ripple 28 Hz, PID 30 Hz",
        "Stribeck at cruise, PID 80 Hz",
    ):
        assert 0.5 < study.ratio(label) < 2.0, label


def test_stribeck_at_cruise_oscillates_with_constant_r_only(study):
    const = study.outcome(TELLING, "pid+kf")
    adapt = study.outcome(TELLING, "pid+kf-adaptive")
    pid = study.outcome(TELLING, "pid")
    # measured 828x (1033 nm vs 1.25 nm rms), 3042 nm peak-to-peak at 28.1 Hz
    assert study.ratio(TELLING) > 100
    assert const.cruise_pp_nm > 1000
    # near the constant-R observer's bandwidth, 29.3 Hz
    assert 24 < const.frequency_hz < 33
    # the velocity dips to 0.28 v_max in each cycle
    assert const.min_velocity_ratio < 0.6
    # the adaptive R beats the PID alone (measured 1.25 nm vs 9.2 nm)
    assert adapt.cruise_rms_nm < pid.cruise_rms_nm
    assert adapt.min_velocity_ratio > 0.9


def test_unmodelled_delay_with_a_fast_observer_oscillates_with_constant_r(study):
    # measured 8594x; 2971 nm rms at 114 Hz, the slider reversing (v_min = -6.7 v_max)
    label = "delay 1 ms + fast observer"
    assert study.ratio(label) > 100
    assert study.outcome(label, "pid+kf").min_velocity_ratio < 0


def _residual_gain(observer, frequency, delay):
    """|F - F_hat| / |F| of the observer for a sinusoidal friction force on the mass
    (no current), the position read ``delay`` s late: the disturbance left over after
    the feedforward."""
    T = observer.period
    t = np.arange(round(3.0 / T)) * T
    w = 2 * np.pi * frequency
    # m x'' = -F with F = sin(w t): x = sin(w t) / (m w^2)
    x = np.sin(w * (t - delay)) / (observer.mass * w**2)
    est = observer.run(np.zeros(t.size), x)
    half = t.size // 2
    phasor = np.exp(-1j * w * t[half:])
    force = np.sin(w * t[half:])
    return abs(np.mean((force - est[half:, 2]) * phasor) / np.mean(force * phasor))


def test_ripple_ratio_is_the_ratio_of_the_observers_residual_gains(study):
    # in the linear loop the residual force S(f) F reaches the same PID loop for both R,
    # so the error ratio is |S_const(f)| / |S_adaptive(f)| at f = v / p = 28.6 Hz
    stage = Stage.default()
    obs = KalmanFrictionObserver.paper(stage)
    fast = KalmanFrictionObserver(obs.mass, obs.force_constant, obs.period, obs.Q, obs.R * 401)
    f = 4e-4 / 14e-6
    delay = stage.measurement_delay / stage.sensor_rate
    predicted = _residual_gain(obs, f, delay) / _residual_gain(fast, f, delay)
    # predicted 1.52 (|S| = 1.58 vs 1.04), measured 1.53
    assert study.ratio("ripple 28 Hz, PID 30 Hz") == pytest.approx(predicted, rel=0.03)


def test_the_most_telling_condition_is_chosen_by_ratio_when_none_is_marked():
    conds = [
        Condition("default", "default"),
        Condition("stribeck", "falling friction", {"friction": stribeck_at_cruise()}, 30.0),
    ]
    s = constant_r_study(conditions=conds, distance=DISTANCE)
    assert s.telling == "stribeck"
    assert s.kept["pid+kf"].t.size == s.kept_cruise.size
    assert s.ratio("stribeck") > 100


def test_figure_and_html(study, tmp_path):
    section = study.save(tmp_path)
    assert [f.name for f in section.figures] == [FIGURE_NAME]
    assert section.figures[0].path == tmp_path / f"{FIGURE_NAME}.png"
    assert section.figures[0].path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = section.body
    assert text == study_html(study)
    assert text.count("<tr>") == 1 + len(study.rows())
    assert "&lt;" not in text  # nothing to escape in the default labels ...
    odd = Condition("a<b", "x & y")
    s = constant_r_study(conditions=[odd], distance=1e-3)
    assert "a&lt;b" in study_html(s) and "x &amp; y" in study_html(s)  # ... but escaped


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="unknown Stage field"):
        Condition("x", "y", {"sensor_nois": 1e-9})
    with pytest.raises(ValueError, match="r_scale"):
        Condition("x", "y", r_scale=0.0)
    with pytest.raises(ValueError, match="unique"):
        constant_r_study(conditions=[Condition("x", ""), Condition("x", "")])
    with pytest.raises(ValueError, match="distance"):
        cruise_move(6250.0, 5e-4)
    with pytest.raises(ValueError, match="non-empty"):
        constant_r_study(conditions=[])
    stage = Stage.default()
    slow = stage.replace(sensor_rate=12_500.0, control_rate=3_125.0)
    with pytest.raises(ValueError, match="observer period"):
        sliding_loop_poles(stage, PID.for_stage(stage), KalmanFrictionObserver.paper(slow))


def test_friction_slope_matches_the_stribeck_curve():
    # GMS in steady sliding: F = Fc + (Fs - Fc) exp(-(v/vs)^2) + sigma2 v, so
    # dF/dv = -2 (Fs - Fc) v / vs^2 exp(-(v/vs)^2) + sigma2
    v, vs = 4e-4, 5e-4
    exact = -2 * 0.6 * v / vs**2 * math.exp(-((v / vs) ** 2)) + 2.0
    assert friction_slope(stribeck_at_cruise(), v) == pytest.approx(exact, rel=1e-6)
    assert exact == pytest.approx(-1010.4, abs=0.1)
    # the default stage: viscous only at 0.4 mm/s (its Stribeck drop ends near 0.2 mm/s)
    assert friction_slope(Stage.default().friction, v) == pytest.approx(2.0, abs=1e-3)


# -- the linearised sliding loop ----------------------------------------------------------
def _matched(a, b, tol):
    """Every eigenvalue of ``a`` has a partner in ``b`` within ``tol`` (and vice versa)."""
    a, b = list(a), list(b)
    assert len(a) == len(b)
    for z in a:
        j = int(np.argmin([abs(z - w) for w in b]))
        assert abs(z - b[j]) < tol, (z, b[j])
        b.pop(j)


def test_separation_principle_without_delay():
    # exact observer model (no delay, no friction slope): the loop's poles are the PID
    # loop's and the observer's error dynamics (I - K H) F, Brown & Hwang / any text on
    # observer-based control
    stage = Stage.default().replace(measurement_delay=0)
    pid = PID.for_stage(stage, 80.0)
    obs = KalmanFrictionObserver.paper(stage)
    K = obs.steady_state_gain()
    error_poles = np.linalg.eigvals((np.eye(4) - np.outer(K, obs.H)) @ obs.F)
    expected = np.concatenate((sliding_loop_poles(stage, pid), error_poles))
    _matched(sliding_loop_poles(stage, pid, obs), expected, 1e-7)


def test_pid_loop_poles_match_scipy_transfer_functions():
    # plant kA / (m s^2 + c s) (friction slope c) by ZOH (scipy cont2discrete), PID
    # C(z) = kp + ki T z / (z - 1) + 2 kd (z - 1) / ((2 tau + T) z - (2 tau - T)); the
    # closed-loop poles solve den_C den_P + num_C num_P = 0
    stage = Stage.default().replace(measurement_delay=0)
    T = stage.control_period
    pid = PID.for_stage(stage, 40.0)
    kp, ki, kd, _, tau = pid.pack(T)[:5]
    c = -500.0
    num, den, _ = signal.cont2discrete(
        ([stage.force_constant], [stage.mass, c, 0.0]), T, method="zoh"
    )
    num_p, den_p = np.trim_zeros(num[0], "f"), den
    a, b = 2 * tau + T, 2 * tau - T
    # common denominator (z - 1)(a z - b)
    den_c = np.polymul([1.0, -1.0], [a, -b])
    num_c = (
        kp * den_c
        + ki * T * np.polymul([1.0, 0.0], [a, -b])
        + 2 * kd * np.polymul([1.0, -1.0], [1.0, -1.0])
    )
    expected = np.roots(np.polyadd(np.polymul(den_c, den_p), np.polymul(num_c, num_p)))
    got = sliding_loop_poles(stage, pid, friction_slope=c)
    # the other poles of the state map are 0 (copies of x, u and e held for one period; a
    # defective double 0 that rounding splits into +-2e-8j)
    got = got[np.abs(got) > 1e-6]
    _matched(got, expected, 1e-8)


@pytest.fixture(scope="module")
def thresholds():
    stage = Stage.default()
    pid = PID.for_stage(stage, 30.0)
    obs = KalmanFrictionObserver.paper(stage)
    factor = VelocityScaledR.paper().factor(4e-4)
    return {
        "pid": critical_negative_slope(stage, pid),
        "pid+kf": critical_negative_slope(stage, pid, obs),
        "pid+kf-adaptive": critical_negative_slope(stage, pid, obs, r_factor=factor),
    }


def test_constant_r_lowers_the_tolerated_negative_slope(thresholds):
    # measured 1347 (PID), 893 (constant R), 1218 N s/m (adaptive R at 0.4 mm/s)
    pid, const, adapt = (thresholds[c][0] for c in CONTROLLERS)
    assert const < 0.75 * pid
    assert const < adapt < pid
    # the PID alone tolerates about 0.72 m w_c (measured 0.715 at 20-100 Hz)
    assert pid / (10.0 * 2 * np.pi * 30.0) == pytest.approx(0.715, rel=0.02)
    # the constant-R loop fails at the observer's bandwidth (29.0 Hz vs 29.3 Hz)
    assert thresholds["pid+kf"][1] == pytest.approx(29.3, rel=0.05)


def _stribeck_stage(slope):
    """Default stage with the cruise-speed Stribeck drop set for dF/dv = -slope at 0.4 mm/s."""
    v, vs = 4e-4, 5e-4
    drop = slope / (2 * v / vs**2 * math.exp(-((v / vs) ** 2)))
    friction = GMS.from_presliding(
        coulomb_force=0.5,
        static_force=0.5 + drop,
        presliding_distance=2e-6,
        n_elements=16,
        stribeck_velocity=vs,
        attraction=2e3,
    )
    return Stage.default().replace(friction=friction)


@pytest.mark.parametrize("margin", [0.9, 1.1])
def test_simulation_crosses_the_linear_threshold(thresholds, margin):
    # the linearised threshold (893 N s/m, 29.0 Hz) against the nonlinear GMS loop;
    # measured: 0.9x -> 0.94 nm rms (quiet), 1.1x -> 857 nm rms at 28.1 Hz
    slope, freq = thresholds["pid+kf"]
    stage = _stribeck_stage(margin * slope)
    ref = cruise_move(stage.control_rate, DISTANCE)
    result = simulate(stage, ref, PID.for_stage(stage, 30.0), KalmanFrictionObserver.paper(stage))
    mask = cruise_window(result, ref)
    err = (result.reference - result.position)[mask]
    rms = float(np.std(err)) * 1e9
    if margin < 1:
        assert rms < 5.0
    else:
        assert rms > 100.0
        spectrum = np.abs(np.fft.rfft((err - err.mean()) * np.hanning(err.size)))
        peak = np.fft.rfftfreq(err.size, 1 / stage.control_rate)[np.argmax(spectrum[1:]) + 1]
        assert peak == pytest.approx(freq, rel=0.1)


def test_a_condition_the_stage_cannot_be_tuned_for_is_skipped_not_fatal():
    # a 1 kHz stage: 1 ms of delay leaves no phase for an 80 Hz crossover at 45 deg
    from nanostage import Stage

    slow = Stage.default().replace(sensor_rate=1000.0, control_rate=1000.0, measurement_delay=0)
    conds = [c for c in default_conditions() if c.label.startswith(("delay", "default"))]
    study = constant_r_study(slow, conditions=conds, distance=1e-3, workers=1)
    skipped = [o for o in study.outcomes if o.reason.startswith("skipped")]
    assert skipped and all(o.label.startswith("delay") and not o.stable for o in skipped)
    assert study.kept  # the telling condition falls back to one that ran
    assert "skipped" in study_html(study)
