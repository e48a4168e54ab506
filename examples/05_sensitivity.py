"""Example 5: how the headline figures depend on the default stage's uncertain values.

For the founding paper's headline case (0.5 Hz / 2000 nm sine, NRMSE over periods 2-3)
this varies one value of ``Stage.default()`` (or the PID crossover) at a time and prints
the NRMSE with the PID alone, with the observer, and their ratio. docs/calibration.md
quotes its output.

Run: ``python examples/05_sensitivity.py``
"""

from __future__ import annotations

from nanostage import PID, KalmanFrictionObserver, Stage, simulate, sine
from nanostage.friction import GMS
from nanostage.studies import DEFAULT_BANDWIDTH_HZ


def friction(scale: float = 1.0, presliding_distance: float = 2e-6) -> GMS:
    """The default GMS with its forces scaled and its pre-sliding distance changed."""
    return GMS.from_presliding(
        coulomb_force=0.2 * scale,
        static_force=0.25 * scale,
        presliding_distance=presliding_distance,
        n_elements=16,
        stribeck_velocity=1e-4,
        viscous_coefficient=2.0,
        attraction=2e3,
    )


def cases() -> list[tuple[str, Stage, float]]:
    base = Stage.default()
    bw = DEFAULT_BANDWIDTH_HZ
    out = [("default", base, bw)]
    out += [(f"PID crossover {b:g} Hz", base, b) for b in (30.0, 50.0, 120.0)]
    out += [(f"friction x{s:g}", base.replace(friction=friction(s)), bw) for s in (0.5, 2.0)]
    out += [
        (f"pre-sliding distance {d * 1e6:g} um", base.replace(friction=friction(1, d)), bw)
        for d in (0.5e-6, 10e-6)
    ]
    out += [(f"mass {m:g} kg", base.replace(mass=m), bw) for m in (5.0, 20.0)]
    out += [("sensor noise 3 nm", base.replace(sensor_noise=3e-9), bw)]
    out += [("measurement delay 0", base.replace(measurement_delay=0), bw)]
    return out


def main() -> None:
    print(f"{'case':<28} {'PID %':>8} {'PID+KF %':>9} {'ratio':>6}")
    for label, stage, bw in cases():
        ref = sine(2e-6, 0.5, 6.0, stage.control_rate)
        pid = PID.for_stage(stage, bw)
        alone = simulate(stage, ref, pid).nrmse(start=2.0)
        kf = simulate(stage, ref, pid, KalmanFrictionObserver.paper(stage)).nrmse(start=2.0)
        print(f"{label:<28} {alone:8.3f} {kf:9.4f} {alone / kf:6.1f}")


if __name__ == "__main__":
    main()
