"""Honest flags: a limit cycle, a slider that does not follow, a plant integration that
diverges, and the PID bandwidth range, each on a case known to have it and one known not
to."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nanostage import PID, KalmanFrictionObserver, Stage, simulate
from nanostage.sim import _stats
from nanostage.sim._stats import N_REVERSAL_STATE, R_COUNT, count_reversals
from nanostage.sim.verdicts import RunStats
from nanostage.studies.constant_r.conditions import one_ms_of_delay
from nanostage.studies.constant_r.cruise import cruise_move
from nanostage.studies.controllers import Controller, build_controller
from nanostage.trajectory import sine


def naive_reversals(x, h):
    """Turns by more than 2 h, written plainly: the last extreme and the direction."""
    direction, ext, lo, hi, count = 0, None, x[0], x[0], 0
    for xi in x[1:]:
        if direction == 0:
            lo, hi = min(lo, xi), max(hi, xi)
            if hi - lo > 2 * h:
                direction, ext = (1 if xi == hi else -1), xi
        elif direction * (xi - ext) > 0:
            ext = xi
        elif direction * (ext - xi) > 2 * h:
            count, direction, ext = count + 1, -direction, xi
    return count


@pytest.mark.kernel
def test_reversal_kernel_equals_its_twin_over_random_signals_and_chunks():
    rng = np.random.default_rng(11)
    for case in range(200):
        x = np.cumsum(rng.standard_normal(rng.integers(2, 400)))
        h = float(rng.uniform(0.0, 3.0))
        state = np.zeros(N_REVERSAL_STATE)
        cuts = np.sort(rng.integers(0, x.size, 3))
        for part in np.split(x, cuts):
            count_reversals(np.ascontiguousarray(part), h, state)
        assert state[R_COUNT] == naive_reversals(list(x), h), (case, h)
    # a sinusoid of amplitude above 2 h reverses twice per period: 10 periods, 20 turns
    t = np.linspace(0.0, 10.0, 10_001)
    state = np.zeros(N_REVERSAL_STATE)
    count_reversals(np.sin(2 * np.pi * t), 0.25, state)
    assert state[R_COUNT] == 20


@pytest.mark.kernel
def test_chunk_moments_equal_numpy_and_merged_chunks_the_whole():
    """The compiled moments of a chunk against NumPy's (mean, centred sums, dot, max,
    min; pairwise sums there, sequential here: equal to 1e-12 relative), and the moments
    merged over chunks (Chan, Golub & LeVeque's update) against the whole run's."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        n = int(rng.integers(1, 3000))
        r = rng.standard_normal(n) * 1e-6 + 3e-6
        y = r + rng.standard_normal(n) * 1e-8
        m = np.zeros(_stats.N_MOMENTS)
        _stats.chunk_moments(r, y, m)
        dr, dy, e = r - r.mean(), y - y.mean(), r - y
        expected = [r.mean(), y.mean(), dr @ dr, dy @ dy, dr @ dy, e @ e, np.abs(e).max()]
        expected += [r.min(), r.max(), y.min(), y.max()]
        np.testing.assert_allclose(m, expected, rtol=1e-12, atol=0.0)
    r = np.sin(np.linspace(0.0, 20.0, 5000)) * 1e-6
    y = r + rng.standard_normal(r.size) * 1e-8
    whole, parts = RunStats(0.0, r.size, 1.0, 1e-9), RunStats(0.0, r.size, 1.0, 1e-9)
    whole.add(0, r, y)
    for k0 in range(0, r.size, 777):
        parts.add(k0, r[k0 : k0 + 777], y[k0 : k0 + 777])
    a, b = whole.result(), parts.result()
    assert a.samples == b.samples == r.size and a.peak_error == b.peak_error
    for name in ("nrmse_percent", "rms_error", "correlation", "range_ratio"):
        assert math.isclose(getattr(a, name), getattr(b, name), rel_tol=1e-12), name
    assert a.error_reversals == b.error_reversals


def _delay_case(controller: Controller):
    # the constant-R study's "delay 1 ms + fast observer" condition (conditions.py):
    # 25 sensor samples of delay the observer does not model, R / 1e4
    stage = Stage.default().replace(measurement_delay=one_ms_of_delay(Stage.default()))
    pid, comp = build_controller(controller, stage, 80.0, r_scale=1e-4)
    return simulate(stage, cruise_move(stage.control_rate), pid, comp)


def test_the_constant_r_delay_case_cycles_and_the_pid_alone_does_not():
    # the study's table (summary.json of `nanostage reproduce`): with PID + KF the cruise
    # error is 8422 nm peak to peak at 114 Hz, yet the run was "stable"; the PID alone
    # keeps 20 nm
    cycling = _delay_case(Controller.PID_KF)
    assert cycling.stable and cycling.limit_cycle
    v = cycling.verdicts()
    assert v.limit_cycle_hz == pytest.approx(114.0, rel=0.05)
    assert cycling.tracking  # the slider follows the 2 mm move, around its cycle
    calm = _delay_case(Controller.PID)
    assert calm.stable and not calm.limit_cycle and calm.tracking
    assert "limit_cycle=True" in repr(cycling) and "limit_cycle=False" in repr(calm)
    summary = cycling.summary()
    assert summary["limit_cycle"] is True and summary["limit_cycle_hz"] > 100


def test_the_paper_sine_runs_do_not_cycle():
    # the error of a friction-dominated PID spikes at each reversal and recovers: a few
    # turns per reference reversal, not a cycle (founding paper, Figs. 4/5)
    stage = Stage.default()
    for frequency in (0.5, 1.5):
        ref = sine(1e-5, frequency, 4.0 / frequency, stage.control_rate)
        for controller in Controller:
            pid, comp = build_controller(controller, stage, 80.0)
            res = simulate(stage, ref, pid, comp, metric_start=1.0 / frequency)
            assert res.stable and not res.limit_cycle and res.tracking, (frequency, controller)


def test_a_slider_that_never_moves_is_stable_but_not_tracking():
    # a 0.01 Hz crossover: kp = m w_c^2 / (k_A |c|) ~ 3e-3 A/m, a force of ~1e-7 N for a
    # 2 µm error against 0.2 N of Coulomb friction: only the bristles deflect (pre-sliding,
    # nanometres), the slider never slides, and the loop cannot diverge
    stage = Stage.default()
    ref = sine(2e-6, 0.5, 4.0, stage.control_rate)
    stuck = simulate(stage, ref, PID.for_stage(stage, 0.01), metric_start=2.0)
    assert stuck.stable and stuck.tracking is False
    assert np.ptp(stuck.position) < 0.01 * np.ptp(stuck.reference)
    v = stuck.verdicts()
    assert v.range_ratio < 0.5
    assert "tracking=False" in repr(stuck) and stuck.summary(2.0)["tracking"] is False
    moving = simulate(stage, ref, PID.for_stage(stage), metric_start=2.0)
    assert moving.tracking is True and moving.verdicts().correlation > 0.999


def test_a_constant_reference_is_not_judged():
    stage = Stage.default()
    ref = sine(2e-6, 0.5, 0.2, stage.control_rate)
    res = simulate(stage, ref, PID.for_stage(stage), duration=0.2, metric_start=0.0)
    assert res.tracking is True
    at_rest = res.verdicts(start=10.0)  # an empty window
    assert at_rest.samples == 0 and at_rest.tracking is None


def test_plant_integration_divergence_is_named():
    # a 1 mg slider on the default GMS: bristle stiffness 15.6 kN/m per element, so
    # w dt = sqrt(k / m) dt >> 2 at 25 kHz: semi-implicit Euler alternates and grows.
    # 100 substeps resolve it.
    stage = Stage.default().replace(mass=1e-6)
    ref = sine(2e-6, 0.5, 0.5, stage.control_rate)
    coarse = stage.replace(substeps=1)
    res = simulate(coarse, ref, PID.for_stage(coarse), KalmanFrictionObserver.paper(coarse))
    assert not res.stable
    assert "the plant integration diverged: raise substeps" in res.reason
    fine = stage.replace(substeps=100)
    res = simulate(fine, ref, PID.for_stage(fine), KalmanFrictionObserver.paper(fine))
    assert res.stable and "integration" not in res.reason


def test_a_loop_divergence_is_not_called_an_integration_one():
    # a gain far past the tuned one with a long delay: the loop, not the plant, diverges
    stage = Stage.default().replace(measurement_delay=8, current_limit=1e3)
    wild = PID(kp=5e7, ki=0.0, kd=0.0, derivative_cutoff_hz=1e3)
    res = simulate(stage, sine(2e-6, 1.0, 1.0, stage.control_rate), wild)
    assert not res.stable and res.reason.startswith("diverged at t")


def test_bandwidth_range_is_the_rule_own():
    stage = Stage.default()
    high = PID.max_bandwidth_hz(stage)
    # docs: about 535 Hz on the default stage (120 µs of loop delay, filter at 0.45 fs)
    assert high == pytest.approx(535.76, abs=0.01)
    PID.for_stage(stage, high)
    with pytest.raises(ValueError, match=r"bandwidth_hz must be <= 535\.8 Hz.*phase_margin_deg"):
        PID.for_stage(stage, high * (1 + 1e-9))
    low = PID.min_bandwidth_hz(stage)
    pid = PID.for_stage(stage, low * 1.01)
    assert pid.ki >= 2.2e-308 and math.isfinite(1 / pid.derivative_cutoff_hz)
    with pytest.raises(ValueError, match=r"bandwidth_hz must be >= 1\.12e-103 Hz"):
        PID.for_stage(stage, 1e-300)
    # the extremes of the stage's mass and force constant stay representable
    for mass, ka in ((1e-6, 1e6), (1e6, 1e-6)):
        st = stage.replace(mass=mass, force_constant=ka)
        PID.for_stage(st, PID.max_bandwidth_hz(st))
        PID.for_stage(st, PID.min_bandwidth_hz(st) * 1.01)
