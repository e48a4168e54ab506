"""Closed loop: compiled vs plain NumPy, observer vs filterpy, cold and warm starts.

Everything is measured in this run, on this machine:

1. real-time factor (simulated s per wall s) of ``simulate`` on ``Stage.default()`` with the
   paper's observer (4 s sine at 0.5 Hz / 2000 nm, and the 10 mm linear move with return);
2. the same loop written plainly in Python/NumPy (``tests/naive.py``, the reference the
   tests compare against) and the ratio;
2b. the flexible plant (a 250 Hz mode, one period of command delay, Hall commutation) on
   the same sine, as a ratio to the rigid default measured just before it;
3. one observer step (predict + update) in ns against filterpy's ``KalmanFilter`` and the
   ratio;
4. cold start: a fresh interpreter with an empty numba cache, import plus the first
   ``simulate`` (compilation included); warm ``nanostage simulate`` of a 4 s sine as a
   command (wall time of the whole process).

Targets (one core): real-time factor >= 1000, >= 100x the NumPy loop, observer step >= 100x
filterpy, cold start < 10 s, warm command < 1.5 s.

Run: ``.venv/bin/python benchmarks/bench_closed_loop.py``
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import naive  # noqa: E402
from nanostage import (  # noqa: E402
    PID,
    FlexibleMode,
    KalmanFrictionObserver,
    Stage,
    point_to_point,
    simulate,
    sine,
)
from nanostage.sim.simulate import reference_at_control_rate  # noqa: E402


def best_of(func, repeat: int = 5) -> float:
    """Smallest wall time of ``repeat`` calls (s)."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - t0)
    return best


def closed_loop() -> None:
    stage = Stage.default()
    pid = PID.for_stage(stage)
    obs = KalmanFrictionObserver.paper(stage)
    sine_ref = sine(2e-6, 0.5, 4.0, stage.control_rate)
    move = point_to_point(
        1e-2, 4e-4, 2e-3, 3e-4, stage.control_rate, dwell=1.0, return_trip=True, origin_dwell=1.0
    )
    simulate(stage, sine_ref, pid, obs)  # compile or load the cache
    t_sine = best_of(lambda: simulate(stage, sine_ref, pid, obs))
    t_move = best_of(lambda: simulate(stage, move, pid, obs), repeat=3)
    rtf_sine = sine_ref.duration / t_sine
    rtf_move = move.duration / t_move

    short = sine(2e-6, 0.5, 0.4, stage.control_rate)
    ref = reference_at_control_rate(short, stage.control_rate)
    t_naive = best_of(
        lambda: naive.closed_loop(stage, ref, pid, obs, naive.GMSTwin(stage.friction), 0),
        repeat=2,
    )
    rtf_naive = (ref.size / stage.control_rate) / t_naive
    print("closed loop on Stage.default() with the paper's observer")
    print(f"  compiled, 4 s sine         real-time factor {rtf_sine:9.0f}")
    print(f"  compiled, {move.duration:.1f} s linear move real-time factor {rtf_move:9.0f}")
    print(f"  plain NumPy twin           real-time factor {rtf_naive:9.2f}")
    print(f"  ratio compiled / NumPy     {rtf_sine / rtf_naive:9.0f}x   (target >= 100x)")
    print(f"  target real-time factor >= 1000: {'met' if rtf_sine >= 1000 else 'NOT met'}")


def flexible_plant() -> None:
    # designed on the rigid nominal stage (the plant is not the model); 40 Hz keeps the
    # loop stable with the mode (80 Hz is not at 250 Hz: docs/stage.md)
    nominal = Stage.default()
    plant = nominal.replace(mode=FlexibleMode(250.0), command_delay=1, hall_pitch=0.032)
    pid = PID.for_stage(nominal, 40.0)
    obs = KalmanFrictionObserver.paper(nominal)
    ref = sine(2e-6, 0.5, 4.0, nominal.control_rate)
    simulate(plant, ref, pid, obs)  # compile or load the cache
    t_rigid = best_of(lambda: simulate(nominal, ref, pid, obs))
    t_flex = best_of(lambda: simulate(plant, ref, pid, obs))
    print("flexible plant (250 Hz mode, command delay 1, Hall commutation), 4 s sine")
    print(
        f"  real-time factor rigid {ref.duration / t_rigid:9.0f}   flexible "
        f"{ref.duration / t_flex:9.0f}   ratio flexible / rigid {t_rigid / t_flex:5.2f}"
    )


def observer_step() -> None:
    from filterpy.kalman import KalmanFilter

    stage = Stage.default()
    obs = KalmanFrictionObserver.paper(stage)
    n = 200_000
    rng = np.random.default_rng(0)
    u = 0.01 * rng.standard_normal(n)
    z = 1e-9 * np.cumsum(rng.standard_normal(n))
    obs.run(u[:10], z[:10])
    t_ours = best_of(lambda: obs.run(u, z)) / n

    kf = KalmanFilter(dim_x=4, dim_z=1, dim_u=1)
    kf.F, kf.B = obs.F.copy(), obs.B.reshape(4, 1).copy()
    kf.H, kf.Q, kf.R = obs.H.reshape(1, 4).copy(), obs.Q.copy(), np.array([[obs.R]])
    m = 5_000
    uu = u[:m].reshape(-1, 1, 1)
    zz = z[:m].reshape(-1, 1, 1)

    def filterpy_run() -> None:
        kf.x, kf.P = np.zeros((4, 1)), obs.P0.copy()
        for k in range(m):
            kf.predict(u=uu[k])
            kf.update(zz[k])

    t_fp = best_of(filterpy_run, repeat=3) / m
    print("observer step (predict + update)")
    print(
        f"  nanostage {t_ours * 1e9:8.1f} ns   filterpy {t_fp * 1e9:8.0f} ns   "
        f"ratio {t_fp / t_ours:6.0f}x   (target >= 100x)"
    )


def starts() -> None:
    code = (
        "import time; t0 = time.perf_counter()\n"
        "from nanostage import PID, KalmanFrictionObserver, Stage, simulate, sine\n"
        "s = Stage.default()\n"
        "simulate(s, sine(2e-6, 0.5, 4.0, s.control_rate), PID.for_stage(s),"
        " KalmanFrictionObserver.paper(s))\n"
        "print(time.perf_counter() - t0)\n"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        cold = float(
            subprocess.run(
                [sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True
            ).stdout
        )
        warm_import = float(
            subprocess.run(
                [sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True
            ).stdout
        )
        cli = [sys.executable, "-m", "nanostage.cli", "simulate", "--duration-s", "4"]
        with tempfile.TemporaryDirectory() as out:
            subprocess.run([*cli, "--out", out], env=env, check=True, capture_output=True)
            t0 = time.perf_counter()
            subprocess.run([*cli, "--out", out], env=env, check=True, capture_output=True)
            warm_cli = time.perf_counter() - t0
    print("starts (fresh interpreter)")
    print(f"  cold, empty numba cache: import + first simulate {cold:6.2f} s  (target < 10 s)")
    print(f"  warm cache: import + first simulate               {warm_import:6.2f} s")
    print(
        f"  warm `nanostage simulate` of a 4 s sine (process) {warm_cli:6.2f} s  (target < 1.5 s)"
    )


if __name__ == "__main__":
    closed_loop()
    flexible_plant()
    observer_step()
    starts()
