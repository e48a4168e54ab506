"""Example 9: why the innovation-based R laws hurt in the loop (docs/compensators.md).

On the default stage and the paper's headline sine (0.5 Hz / 2000 nm, 4 s), the Kalman
observer with the physical tuning (``KalmanFrictionObserver.physical``: R the sensor's
variance, the paper's gain) is run with a constant R, and with the covariance-matching law
with and without its ceiling on R. Prints the NRMSE, the mean closed-loop NIS, the final R
over the prior R and the RMS innovation: the NIS far above 1 at the true sensor variance
shows that the innovations measure the friction model's error, not the sensor.

Run: ``python examples/12_adaptive_r_in_the_loop.py``
"""

from __future__ import annotations

import numpy as np

from nanostage import PID, KalmanFrictionObserver, Stage, sine
from nanostage.compensators import CovarianceMatchingR
from nanostage.compensators._kernels import kalman as kk
from nanostage.sim._runner import prepare, reference_chunk


def run(stage: Stage, obs: KalmanFrictionObserver) -> tuple[float, float, float, float]:
    ref = sine(2e-6, 0.5, 4.0, stage.control_rate)
    pid = PID.for_stage(stage)
    n = 25_000
    r = reference_chunk(ref, stage.control_rate, 0, n)
    run = prepare(stage, ref, pid, obs, 0, n, float(r[0]), float(np.ptp(r)))
    trace = run.step(r)
    t = np.arange(n) * stage.control_period
    w = t >= 2.0
    e = r - trace[:, 2]
    nrmse = 100 * np.sqrt(np.mean(e[w] ** 2) / np.var(r[w]))
    s = run.compensator[2]
    law = obs.r_schedule
    prior = obs.R / obs.scale[0] ** 2
    r_ratio = s[kk.S_R + kk.RS_R] / prior if isinstance(law, CovarianceMatchingR) else 1.0
    return nrmse, float(trace[:, 8].mean()), r_ratio, float(np.sqrt(np.mean(trace[:, 7] ** 2)))


def main() -> None:
    stage = Stage.default()
    cases = {
        "constant R (physical)": KalmanFrictionObserver.physical(stage),
        "covariance matching, R <= 100 R0": KalmanFrictionObserver.physical(
            stage, CovarianceMatchingR()
        ),
        "covariance matching, no ceiling": KalmanFrictionObserver.physical(
            stage, CovarianceMatchingR(max_factor=1e30)
        ),
    }
    print(f"{'law':<34} {'NRMSE %':>9} {'mean NIS':>10} {'R_end/R0':>10} {'innov rms':>11}")
    for name, obs in cases.items():
        nrmse, nis, ratio, innov = run(stage, obs)
        print(f"{name:<34} {nrmse:9.4f} {nis:10.4g} {ratio:10.3g} {innov * 1e9:9.3g} nm")


if __name__ == "__main__":
    main()
