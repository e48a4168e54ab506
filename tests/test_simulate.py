"""The compiled closed loop against its plain NumPy twin (tests/naive.py), and its contract:
deterministic per seed, divergence as a status, the founding paper's headline behaviour."""

from __future__ import annotations

import json

import numpy as np
import pytest

import naive
from nanostage import PID, KalmanFrictionObserver, Stage, VelocityScaledR, simulate
from nanostage.friction import LuGre, Stribeck
from nanostage.sim import SIGNALS
from nanostage.sim.simulate import reference_at_control_rate
from nanostage.trajectory import point_to_point, sine

LUGRE = dict(sigma0=1.25e5, sigma1=300.0, sigma2=2.0, Fc=0.2, Fs=0.25, vs=1e-4)


def _lugre_stage(**changes) -> Stage:
    p = LUGRE
    friction = LuGre(p["sigma0"], p["sigma1"], p["sigma2"], p["Fc"], p["Fs"], p["vs"])
    base = dict(
        mass=10.0,
        force_constant=10.0,
        friction=friction,
        sensor_noise=0.3e-9,
        force_noise=2e-3,
        measurement_delay=1,
        substeps=2,
        offset_current=1e-3,
        ripple_amplitude=5e-3,
        ripple_period=1e-6,
    )
    base.update(changes)
    return Stage(**base)


def _compare(stage, twin_friction, observer, duration=0.15, seed=3):
    ref_traj = sine(2e-6, 1.0, duration, stage.control_rate)
    pid = PID.for_stage(stage, 80.0)
    res = simulate(stage, ref_traj, pid, observer, seed=seed)
    ref = reference_at_control_rate(ref_traj, stage.control_rate)
    twin = naive.closed_loop(stage, ref, pid, observer, twin_friction, seed)
    got = naive.recorded(res)
    assert res.stable
    return got, twin


@pytest.mark.kernel
@pytest.mark.parametrize("adaptive", [False, True])
def test_loop_equals_numpy_twin_lugre(adaptive):
    # every block of the loop (delay line, DAC, noise order, observer ordering, PID) as in
    # the plain twin: agreement to rounding
    stage = _lugre_stage()
    obs = KalmanFrictionObserver.paper(stage, adaptive=adaptive)
    got, twin = _compare(stage, naive.LuGreTwin(**LUGRE), obs)
    scale = np.abs(twin).max(axis=0)
    scale[scale == 0] = 1.0
    err = np.abs(got - twin).max(axis=0) / scale
    assert err.max() < 1e-9, err


@pytest.mark.kernel
def test_loop_equals_numpy_twin_stribeck_without_observer():
    friction = Stribeck(0.2, 0.25, 1e-4, viscous_coefficient=2.0)
    stage = _lugre_stage(friction=friction, substeps=4, measurement_delay=0)
    got, twin = _compare(stage, naive.StribeckTwin(0.2, 0.25, 1e-4, sigma2=2.0), None)
    scale = np.abs(twin).max(axis=0)
    scale[scale == 0] = 1.0
    assert (np.abs(got - twin).max(axis=0) / scale).max() < 1e-9


@pytest.mark.kernel
def test_loop_equals_numpy_twin_on_the_default_stage():
    stage = Stage.default()
    obs = KalmanFrictionObserver.paper(stage)
    got, twin = _compare(stage, naive.GMSTwin(stage.friction), obs, duration=0.3)
    scale = np.abs(twin).max(axis=0)
    scale[scale == 0] = 1.0
    assert (np.abs(got - twin).max(axis=0) / scale).max() < 1e-9


def test_same_seed_same_result_other_seed_other_noise():
    stage = _lugre_stage()
    ref = sine(2e-6, 1.0, 0.2, stage.control_rate)
    pid = PID.for_stage(stage, 80.0)
    a = simulate(stage, ref, pid, seed=7)
    b = simulate(stage, ref, pid, seed=7)
    c = simulate(stage, ref, pid, seed=8)
    assert np.array_equal(a.measured_position, b.measured_position)
    assert not np.array_equal(a.measured_position, c.measured_position)


def test_divergence_is_a_status_not_an_exception():
    stage = _lugre_stage()
    ref = sine(2e-6, 1.0, 1.0, stage.control_rate)
    # a gain ten times past the tuned one with a long delay: the loop is unstable
    wild = PID(kp=5e7, ki=0.0, kd=0.0, derivative_cutoff_hz=1e3)
    res = simulate(stage.replace(measurement_delay=8, current_limit=1e3), ref, wild)
    assert not res.stable
    assert "diverged" in res.reason
    assert res.t.size < 6250
    assert np.all(np.isfinite(res.measured_position))


def test_long_saturation_is_flagged():
    stage = _lugre_stage(current_limit=0.01)  # 0.1 N cannot overcome 0.25 N of friction
    ref = point_to_point(1e-4, 1e-3, 1e-2, 1e-1, stage.control_rate)
    res = simulate(stage, ref, PID.for_stage(stage, 80.0))
    assert not res.stable
    assert "saturated" in res.reason
    assert res.saturated_fraction > 0.1


def test_headline_behaviour_on_the_default_stage():
    # founding paper, Figs. 4/5: at 0.5 Hz / 2000 nm the PID alone shows error peaks just
    # after the motion reversals (pre-sliding); the friction observer cuts NRMSE ~10x.
    stage = Stage.default()
    ref = sine(2e-6, 0.5, 4.0, stage.control_rate)
    pid = PID.for_stage(stage, 80.0)
    alone = simulate(stage, ref, pid)
    with_kf = simulate(stage, ref, pid, KalmanFrictionObserver.paper(stage))
    assert alone.stable and with_kf.stable
    ratio = alone.nrmse(start=2.0) / with_kf.nrmse(start=2.0)
    assert ratio > 5.0, ratio
    # the largest PID error of each half period comes while the friction rebuilds after
    # the reversal (pre-sliding), within the quarter period before the velocity peaks
    for reversal in (2.5, 3.5):
        w = (alone.t >= reversal - 0.5) & (alone.t < reversal + 0.5)
        t_peak = alone.t[w][np.argmax(np.abs(alone.error[w]))]
        assert reversal <= t_peak < reversal + 0.5, (reversal, t_peak)


def test_result_exports(tmp_path):
    stage = _lugre_stage()
    res = simulate(stage, sine(2e-6, 1.0, 0.05, stage.control_rate), PID.for_stage(stage))
    frame = res.to_frame()
    assert list(frame.columns)[:3] == ["t_s", "reference_m", "position_m"]
    assert len(frame) == res.t.size
    res.save(tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["stable"] is True
    assert summary["rms_error_nm"] == pytest.approx(res.rms_error() * 1e9)
    csv = np.loadtxt(tmp_path / "trace.csv", delimiter=",", skiprows=1)
    assert csv.shape == (res.t.size, len(SIGNALS))
    np.testing.assert_allclose(csv[:, 2], res.position, rtol=1e-9, atol=1e-18)


def test_bad_arguments_name_the_argument():
    stage = _lugre_stage()
    ref = sine(2e-6, 1.0, 0.05, stage.control_rate)
    pid = PID.for_stage(stage)
    with pytest.raises(ValueError, match="plant must be"):
        simulate("stage", ref, pid)
    with pytest.raises(ValueError, match="reference must be"):
        simulate(stage, np.zeros(3), pid)
    with pytest.raises(ValueError, match="controller must be"):
        simulate(stage, ref, None)
    with pytest.raises(ValueError, match="compensator period"):
        other = KalmanFrictionObserver.paper(stage.replace(control_rate=5000.0))
        simulate(stage, ref, pid, other)
    with pytest.raises(ValueError, match="seed"):
        simulate(stage, ref, pid, seed=-1)


def test_velocity_scaled_r_lowers_the_gain_at_speed():
    stage = _lugre_stage()
    sched = VelocityScaledR(reference_velocity=1e-5)
    obs = KalmanFrictionObserver.paper(stage)
    assert obs.bandwidth_hz(R=obs.R * sched.factor(1e-4)) < obs.bandwidth_hz()
