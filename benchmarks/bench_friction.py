"""Friction kernels: compiled step vs the same code run as plain Python, in one run.

Prints, per model, the compiled cost per step (ns), the plain-Python cost per step
(the identical kernels with ``NUMBA_DISABLE_JIT=1``, in a subprocess) and their ratio.

Run: ``.venv/bin/python benchmarks/bench_friction.py``
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np

N_COMPILED = 1_000_000
N_PLAIN = 20_000
DT = 4e-5  # 25 kHz plant rate


def _velocity(n: int) -> np.ndarray:
    t = np.arange(n) * DT
    return 2e-4 * np.sin(2 * np.pi * 2.0 * t)  # reversals every 0.25 s, up to 0.2 mm/s


def measure(n: int) -> dict[str, float]:
    """Seconds per step of ``response`` for each default model, best of three."""
    from nanostage.friction import response
    from nanostage.studies.friction_tour import default_models

    v = _velocity(n)
    out = {}
    for name, model in default_models().items():
        response(model, v[:10], DT)  # compile (or load the cache) outside the timing
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            response(model, v, DT)
            best = min(best, time.perf_counter() - t0)
        out[name] = best / n
    return out


def main() -> None:
    if "--plain" in sys.argv:
        print(json.dumps(measure(N_PLAIN)))
        return
    compiled = measure(N_COMPILED)
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    proc = subprocess.run(
        [sys.executable, __file__, "--plain"], env=env, capture_output=True, text=True, check=True
    )
    plain = json.loads(proc.stdout.strip().splitlines()[-1])
    print(f"{'model':<14} {'compiled ns/step':>17} {'plain ns/step':>14} {'ratio':>8}")
    for name, sec in compiled.items():
        print(f"{name:<14} {sec * 1e9:17.1f} {plain[name] * 1e9:14.0f} {plain[name] / sec:8.0f}x")


if __name__ == "__main__":
    main()
