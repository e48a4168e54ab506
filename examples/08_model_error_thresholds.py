"""Example 8: how weak an observer model destabilises the sliding loop (docs/calibration.md).

The PID and the observer are designed on a nominal stage whose force constant (or mass) is
a factor times the plant's; the loop is linearised about steady sliding on flat friction
(``sliding_loop_poles``). Bisects, per PID crossover, the factor below which a pole leaves
the unit circle (poles at z = 1, the observer's dF/dt random walk, left out), for constant
R and for the velocity-scaled R at cruise (R x 401), and checks that a model 1000x too
strong stays stable.

Run: ``python examples/08_model_error_thresholds.py``
"""

from __future__ import annotations

import math

import numpy as np

from nanostage import PID, KalmanFrictionObserver, Stage
from nanostage.studies.constant_r.sliding_stability import sliding_loop_poles


def radius(stage: Stage, pid: PID, field: str, factor: float, r_factor: float) -> float:
    nominal = stage.replace(**{field: factor * getattr(stage, field)})
    z = sliding_loop_poles(stage, pid, KalmanFrictionObserver.paper(nominal), r_factor=r_factor)
    return float(np.abs(z[np.abs(z - 1.0) > 1e-6]).max())


def lowest_stable(stage: Stage, pid: PID, field: str, r_factor: float) -> float:
    lo, hi = 1e-3, 1.0  # unstable at lo, stable at hi (checked)
    if radius(stage, pid, field, lo, r_factor) < 1.0:
        return lo
    while hi / lo > 1.001:
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if radius(stage, pid, field, mid, r_factor) < 1.0 else (mid, hi)
    return hi


def main() -> None:
    stage = Stage.default()
    print(f"{'PID':>6} {'k_A':>7} {'k_A, R x401':>12} {'mass':>7} {'k_A x1000':>10}")
    for bw in (30.0, 40.0, 80.0):
        pid = PID.for_stage(stage, bw)
        ka = lowest_stable(stage, pid, "force_constant", 1.0)
        ka_adaptive = lowest_stable(stage, pid, "force_constant", 401.0)
        mass = lowest_stable(stage, pid, "mass", 1.0)
        strong = radius(stage, pid, "force_constant", 1000.0, 1.0)
        print(f"{bw:4.0f} Hz {ka:7.3f} {ka_adaptive:12.4f} {mass:7.3f} {strong:10.4f}")


if __name__ == "__main__":
    main()
