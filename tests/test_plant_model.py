"""The plant is not the model: the controller side of the loop acts on its nominal stage.

The PID and the compensator are built from a nominal Stage; the simulated plant may
differ. Checked against the plain twin of the loop (tests/naive.py, whose controller side
reads only the PID and the observer) and against the disturbance-observer property: an
observer whose feedforward is divided by its *own* k_A absorbs a force-constant or mass
error of the plant as part of the estimated disturbance, so the PID / PID + observer NRMSE
ratio of the founding paper (eq. 8, 0.5 Hz / 2000 nm, Figs. 4-5) survives the mismatch.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import naive
from nanostage import PID, KalmanFrictionObserver, Stage, simulate, sine
from nanostage.sim.simulate import reference_at_control_rate
from test_simulate import LUGRE, _lugre_stage


@pytest.mark.kernel
@pytest.mark.parametrize("adaptive", [False, True])
def test_loop_equals_numpy_twin_with_a_plant_unlike_its_model(adaptive):
    # the twin's controller reads pid and observer only: the compiled loop must agree to
    # rounding when every plant parameter the controller could mistake differs
    nominal = _lugre_stage()
    plant = dataclasses.replace(
        nominal, mass=13.0, force_constant=8.0, offset_current=-2e-3, current_limit=1.5
    )
    pid = PID.for_stage(nominal, 80.0)
    obs = KalmanFrictionObserver.paper(nominal, adaptive=adaptive)
    traj = sine(2e-6, 1.0, 0.15, plant.control_rate)
    res = simulate(plant, traj, pid, obs, seed=3)
    ref = reference_at_control_rate(traj, plant.control_rate)
    twin = naive.closed_loop(plant, ref, pid, obs, naive.LuGreTwin(**LUGRE), 3)
    got = naive.recorded(res)
    scale = np.abs(twin).max(axis=0)
    scale[scale == 0] = 1.0
    assert res.stable
    assert (np.abs(got - twin).max(axis=0) / scale).max() < 1e-9


def _ratio(plant: Stage, nominal: Stage) -> tuple[float, float]:
    """PID-alone NRMSE and PID / PID + observer ratio on ``plant``, designed on ``nominal``."""
    pid = PID.for_stage(nominal, 80.0)
    obs = KalmanFrictionObserver.paper(nominal)
    ref = sine(amplitude=2e-6, frequency=0.5, duration=4.0, rate=nominal.control_rate)
    alone = simulate(plant, ref, pid).nrmse(start=2.0)
    with_kf = simulate(plant, ref, pid, obs, seed=0).nrmse(start=2.0)
    return alone, alone / with_kf


@pytest.fixture(scope="module")
def nominal_ratio():
    stage = Stage.default()
    return _ratio(stage, stage)


@pytest.mark.parametrize(
    ("field", "factor"),
    [("force_constant", 1.2), ("force_constant", 0.8), ("mass", 1.3)],
)
def test_observer_ratio_survives_a_plant_mismatch(nominal_ratio, field, factor):
    # issue: with F_hat divided by the plant's k_A the ratio fell from 16.1x to 5.6x
    # (+20 %) and 3.9x (-20 %); divided by the observer's own k_A it stays within 20 %
    nominal = Stage.default()
    plant = dataclasses.replace(nominal, **{field: getattr(nominal, field) * factor})
    _, ratio = _ratio(plant, nominal)
    assert abs(ratio / nominal_ratio[1] - 1.0) <= 0.2, (ratio, nominal_ratio)


def test_observer_ratio_at_twice_the_force_constant(nominal_ratio):
    # Doubling the plant's k_A doubles the PID's own loop gain: its integral-dominated
    # error at 0.5 Hz halves (measured 0.587 % -> 0.294 %), so the ratio cannot stay at
    # the nominal 16x even with a perfect observer. What the observer owes is the nominal
    # ratio once that factor is divided out (the defect gave 2.0x).
    nominal = Stage.default()
    plant = dataclasses.replace(nominal, force_constant=2.0 * nominal.force_constant)
    alone, ratio = _ratio(plant, nominal)
    assert alone == pytest.approx(nominal_ratio[0] / 2.0, rel=0.05)
    assert ratio >= 0.8 * nominal_ratio[1] / 2.0, (ratio, nominal_ratio)


def test_compensator_in_the_loop_is_the_nominal_observer():
    # replaying the commands and samples of a mismatched run through the nominal
    # observer's own step (KalmanFrictionObserver.step) gives the run's friction estimate
    nominal = Stage.default()
    plant = dataclasses.replace(nominal, force_constant=1.5 * nominal.force_constant)
    obs = KalmanFrictionObserver.paper(nominal)
    ref = sine(amplitude=2e-6, frequency=0.5, duration=0.5, rate=nominal.control_rate)
    res = simulate(plant, ref, PID.for_stage(nominal), obs, seed=0)
    x0, P0 = obs.init()
    x0[0] += res.reference[0]
    state, u_prev, f_hat = (x0, P0), 0.0, []
    for k in range(res.t.size):
        state, _ = obs.step(state, u_prev, res.measured_position[k])
        f_hat.append(state[0][2])
        u_prev = res.current[k]
    scale = np.abs(res.friction_estimate).max()
    assert np.abs(np.array(f_hat) - res.friction_estimate).max() <= 1e-9 * scale
