"""Peak memory of long ``nanostage simulate`` runs against the 500 MB target.

Each run is ``python -m nanostage.cli simulate ...`` on the default stage, started by a
fresh wrapper process that reads its peak resident set size from
``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss`` (KiB on Linux) once it has ended, so
every run is measured on its own. The baseline is a 60 s run measured in the same
invocation; the 3600 s runs should cost about as much, since the loop runs in chunks,
the trace is streamed and the metrics are kept in one pass.

Run: ``.venv/bin/python benchmarks/bench_memory.py [--full-trace]`` (``--full-trace``
also measures the 3600 s run writing every control period: a 3.3 GB trace.csv and
several minutes).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time

TARGET_MB = 500.0

# one child per run: the wrapper runs the CLI in a grandchild and prints its peak RSS
_WRAPPER = """
import resource, subprocess, sys
code = subprocess.call([sys.executable, "-m", "nanostage.cli", *sys.argv[1:]],
                       stdout=subprocess.DEVNULL)
peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
print(code, peak)
"""


def peak_mb(*args: str) -> tuple[float, float]:
    """Peak RSS (MB) and wall time (s) of ``nanostage simulate args...``."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        out = subprocess.run(
            [sys.executable, "-c", _WRAPPER, "simulate", *args, "--out", f"{tmp}/run"],
            capture_output=True,
            text=True,
            check=True,
        )
        wall = time.perf_counter() - t0
    code, kib = out.stdout.split()
    if code != "0":
        raise RuntimeError(f"nanostage simulate {' '.join(args)} exited {code}")
    return int(kib) / 1024.0, wall


def main() -> None:
    runs = [
        ("60 s sine, full trace (baseline)", ["--duration-s", "60"]),
        ("3600 s sine, --trace-rate 100", ["--duration-s", "3600", "--trace-rate", "100"]),
        ("3600 s sine, --no-trace", ["--duration-s", "3600", "--no-trace"]),
    ]
    if "--full-trace" in sys.argv[1:]:
        runs.append(("3600 s sine, full trace", ["--duration-s", "3600"]))
    base = None
    print(
        "peak RSS of `nanostage simulate` (default stage, Kalman observer); "
        f"target {TARGET_MB:g} MB"
    )
    for label, args in runs:
        mb, wall = peak_mb(*args)
        base = mb if base is None else base
        verdict = "ok" if mb <= TARGET_MB else "OVER"
        print(f"  {label:36s} {mb:7.1f} MB  x{mb / base:5.2f} baseline  {wall:6.1f} s  {verdict}")


if __name__ == "__main__":
    main()
