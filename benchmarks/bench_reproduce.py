"""Wall time of the whole ``nanostage reproduce`` (about 250 simulated seconds), cold and warm.

Each measurement is a fresh ``nanostage reproduce`` process (import, simulations on all
CPUs, figures, report). Cold: with an empty numba cache (compilation included); warm: the
same cache again. For the ratio that parallel runs buy, the simulations alone are also
timed in this process with one worker and with all of them.

Targets on this 2-core machine: warm < 3 s, cold < 30 s.

Run: ``.venv/bin/python benchmarks/bench_reproduce.py``
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time


def command_time(env: dict[str, str], out: str) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "nanostage.cli", "reproduce", "--out", out],
        env=env,
        check=True,
        capture_output=True,
    )
    return time.perf_counter() - t0


def main() -> None:
    from nanostage.studies.paper import run_paper as reproduce

    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        cold = command_time(env, out + "/cold")
        warm = min(command_time(env, out + f"/warm{i}") for i in range(2))
    reproduce(workers=1)  # compile here
    serial = min(reproduce(workers=1).wall_time_s for _ in range(2))
    parallel = min(reproduce().wall_time_s for _ in range(2))
    print("nanostage reproduce (whole command, fresh process)")
    print(
        f"  cold (empty numba cache) {cold:6.2f} s   target < 30 s: "
        f"{'met' if cold < 30 else 'NOT met'}"
    )
    print(
        f"  warm                     {warm:6.2f} s   target <  3 s: "
        f"{'met' if warm < 3 else 'NOT met'}"
    )
    print("simulations only (27 runs, ~250 simulated s)")
    print(
        f"  1 worker {serial:6.2f} s, {os.cpu_count()} workers {parallel:6.2f} s, "
        f"speed-up {serial / parallel:4.2f}x"
    )


if __name__ == "__main__":
    main()
