"""Every compensator passes one conformance suite (as scikit-learn's check_estimator does
for estimators), and unknown kernel codes are refused, for compensators and friction."""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np
import pytest

from nanostage import PID, Stage, simulate, sine
from nanostage.compensators import Compensator, registered
from nanostage.compensators import _kernels as comp_kernels
from nanostage.compensators.kalman import KalmanFrictionObserver
from nanostage.friction import Coulomb, FrictionModel
from nanostage.friction import _kernels as friction_kernels

KINDS = sorted(registered())


def test_registry_is_built_from_the_classes():
    assert registered()["kalman"] is KalmanFrictionObserver
    assert all(issubclass(cls, Compensator) for cls in registered().values())
    assert set(FrictionModel.registered()) == {
        "Coulomb",
        "Stribeck",
        "Dahl",
        "LuGre",
        "ElastoPlastic",
        "GMS",
    }


@pytest.mark.parametrize("kind", KINDS)
def test_conformance_pack(kind):
    stage = Stage.default()
    comp = registered()[kind].for_stage(stage)
    code, params, state = comp.pack(1e-3)
    assert code in comp_kernels.CODES and code != comp_kernels.NONE
    for arr in (params, state):
        assert arr.dtype == np.float64 and arr.ndim == 1 and arr.flags.c_contiguous
        assert np.all(np.isfinite(arr))
    # a fresh state per pack: a run never leaks into the next
    again = comp.pack(1e-3)
    assert again[2] is not state and np.array_equal(again[2], state)
    assert comp.force_constant == stage.force_constant
    assert comp.period == pytest.approx(stage.control_period, rel=1e-15)


@pytest.mark.parametrize("kind", KINDS)
def test_conformance_frozen(kind):
    comp = registered()[kind].for_stage(Stage.default())
    with pytest.raises(dataclasses.FrozenInstanceError):
        comp.force_constant = 1.0


@pytest.mark.parametrize("kind", KINDS)
def test_conformance_at_rest_estimates_no_friction(kind):
    # no command, a constant position: the kernel's estimate stays at zero
    comp = registered()[kind].for_stage(Stage.default())
    code, p, s = comp.pack(2e-6)
    out = np.zeros(comp_kernels.N_OUT)
    for _ in range(1000):
        u_ff = comp_kernels.step(code, p, s, 0.0, 2e-6, 0.0, 0.0, out)
    assert u_ff == 0.0 and out[comp_kernels.OUT_FHAT] == 0.0


@pytest.mark.parametrize("kind", KINDS)
def test_conformance_in_the_loop(kind):
    # fed forward on the paper's headline sine it lowers the PID's error (Figs. 4-5)
    stage = Stage.default()
    comp = registered()[kind].for_stage(stage)
    ref = sine(2e-6, 0.5, 4.0, stage.control_rate)
    pid = PID.for_stage(stage)
    alone = simulate(stage, ref, pid)
    with_comp = simulate(stage, ref, pid, comp, seed=0)
    assert with_comp.stable and with_comp.metadata["observer"] == kind
    assert with_comp.nrmse(start=2.0) < alone.nrmse(start=2.0)


@pytest.mark.parametrize("kind", KINDS)
def test_conformance_period_must_match(kind):
    stage = Stage.default()
    other = dataclasses.replace(stage, control_rate=5_000.0)
    comp = registered()[kind].for_stage(other)
    ref = sine(2e-6, 0.5, 0.1, stage.control_rate)
    with pytest.raises(ValueError, match="compensator period must equal"):
        simulate(stage, ref, PID.for_stage(stage), comp)


def test_not_a_compensator_is_refused():
    stage = Stage.default()
    ref = sine(2e-6, 0.5, 0.1, stage.control_rate)
    with pytest.raises(ValueError, match="compensator must be"):
        simulate(stage, ref, PID.for_stage(stage), "kalman")


def test_unknown_compensator_code_is_refused():
    with pytest.raises(TypeError, match="code must be one of"):

        class Bad(KalmanFrictionObserver):
            code: ClassVar[int] = 99
            kind: ClassVar[str] = "bad"

    out = np.zeros(comp_kernels.N_OUT)
    assert math.isnan(comp_kernels.step(99, np.zeros(1), np.zeros(1), 0.0, 0.0, 0.0, 0.0, out))


def test_packing_an_unknown_code_is_refused_before_the_run():
    stage = Stage.default()

    class Repacked(KalmanFrictionObserver):  # registers under a kind of its own
        kind: ClassVar[str] = "repacked-for-test"

        def pack(self, initial_position=0.0):
            _, p, s = super().pack(initial_position)
            return 99, p, s

    comp = Repacked.paper(stage)
    ref = sine(2e-6, 0.5, 0.1, stage.control_rate)
    with pytest.raises(ValueError, match="kernel code 99"):
        simulate(stage, ref, PID.for_stage(stage), comp)
    del Compensator._registry["repacked-for-test"]


@pytest.mark.kernel
def test_unknown_friction_code_gives_nan_not_gms():
    # before: any unknown code silently ran the GMS kernel
    p = np.zeros(8)
    s = np.zeros(4)
    assert math.isnan(friction_kernels.step(99, p, s, 1e-3, math.nan, 1e-4))


def test_unknown_friction_code_is_refused():
    with pytest.raises(TypeError, match="code must be one of"):

        class Bad(Coulomb):
            code: ClassVar[int] = 99

    class Recoded(Coulomb):  # no own code: an intermediate class, not registered
        pass

    model = Recoded(coulomb_force=0.2)
    object.__setattr__(model, "code", 99)  # a corrupted instance reaching simulate
    stage = dataclasses.replace(Stage.default(), friction=model)
    ref = sine(2e-6, 0.5, 0.1, stage.control_rate)
    with pytest.raises(ValueError, match="kernel code 99"):
        simulate(stage, ref, PID.for_stage(stage))
