"""Example 7: the controller designed on a nominal stage, the plant a different one.

The PID and the Kalman friction observer are built from the nominal default stage; the
simulated plant has its force constant or its mass off by the amounts below. The
observer divides its estimate by its own (nominal) force constant, so it takes the
plant's error as part of the disturbance it cancels, as any disturbance observer does.
Prints the PID-alone and PID + observer NRMSE at 0.5 Hz / 2000 nm (second period) and
their ratio for each plant.

Run: ``python examples/07_plant_model_mismatch.py``
"""

from __future__ import annotations

import dataclasses

from nanostage import PID, KalmanFrictionObserver, Stage, simulate, sine

PLANTS = (
    ("nominal", {}),
    ("k_A +20 %", {"force_constant": 1.2}),
    ("k_A -20 %", {"force_constant": 0.8}),
    ("k_A x2", {"force_constant": 2.0}),
    ("mass +30 %", {"mass": 1.3}),
)


def main() -> None:
    nominal = Stage.default()
    pid = PID.for_stage(nominal, bandwidth_hz=80.0)
    observer = KalmanFrictionObserver.paper(nominal)
    reference = sine(amplitude=2e-6, frequency=0.5, duration=4.0, rate=nominal.control_rate)
    print(f"{'plant':<11} {'PID %':>7} {'PID+KF %':>9} {'ratio':>6}")
    for name, factors in PLANTS:
        plant = dataclasses.replace(
            nominal, **{k: getattr(nominal, k) * f for k, f in factors.items()}
        )
        alone = simulate(plant, reference, pid).nrmse(start=2.0)
        with_kf = simulate(plant, reference, pid, observer).nrmse(start=2.0)
        print(f"{name:<11} {alone:7.3f} {with_kf:9.4f} {alone / with_kf:6.1f}")


if __name__ == "__main__":
    main()
