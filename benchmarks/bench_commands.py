"""Wall time of the commands a user waits for, each a fresh process, warm numba cache.

Each command runs once to warm up (fills the numba cache, the OS file cache), then
``--runs`` times; the best run is printed against its target (issue 13) and, so that a
number from a loaded machine still means something, against two baselines measured in
the same run the same way: ``python -c pass`` (the interpreter) and ``python -c "import
numpy"``. The ratio to the numpy baseline is the figure to compare across runs.

Targets (warm, as a process): ``import nanostage`` <= 0.3 s, ``nanostage simulate
--duration-s 4`` (a 4 s sine) <= 1.0 s, ``nanostage reproduce`` <= 2.5 s (measured with
``--beside none``, the single study, and with the default ``--beside paper-calibrated``,
which runs the whole study twice), ``nanostage identify`` on the EMPS log <= 3 s (the
command of docs/validation.md; skipped when the data are absent: ``--data DIR`` or
``NANOSTAGE_DATA``, default ``../shared/data`` beside the repository).

Run: ``.venv/bin/python benchmarks/bench_commands.py [--runs 3] [--only simulate,identify]``;
``--compare OTHER/.venv/bin/python`` runs every command alternately with another
checkout's install (a before/after comparison under the same load; its column
``other/this`` is the speed-up).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable


def _nanostage(*args: str) -> list[str]:
    return [PY, "-m", "nanostage.cli", *args]


def _use(python: str) -> None:
    global PY
    PY = python


def _emps(data: Path) -> Path:
    return data / "emps" / "DATA_EMPS.mat"


def commands(data: Path) -> list[tuple[str, float | None, list[str] | None]]:
    """``(name, target_s, argv)``: argv None means skipped (no data); ``{out}`` is replaced
    by a new folder for each run."""
    emps = _emps(data)
    identify = None
    if emps.is_file():
        identify = _nanostage(
            "identify",
            str(emps),
            "--position-column",
            "qm",
            "--force-column",
            "vir",
            "--reference-column",
            "qg",
            "--force-scale",
            "gtau",
            "--validate-split",
            "0.5",
            "--model",
            "lugre",
            "--out",
            "{out}",
        )
    return [
        ("python -c pass", None, [PY, "-c", "pass"]),
        ("python -c 'import numpy'", None, [PY, "-c", "import numpy"]),
        ("import nanostage", 0.3, [PY, "-c", "import nanostage"]),
        (
            "simulate --duration-s 4",
            1.0,
            _nanostage("simulate", "--duration-s", "4", "--out", "{out}"),
        ),
        (
            "reproduce --beside none",
            2.5,
            _nanostage("reproduce", "--beside", "none", "--out", "{out}"),
        ),
        ("reproduce (default)", 2.5, _nanostage("reproduce", "--out", "{out}")),
        ("identify EMPS (lugre)", 3.0, identify),
    ]


def run_once(argv: list[str], workdir: Path, index: list[int]) -> tuple[float, float]:
    """Wall time and CPU time (user + sys, the process and the worker processes it
    waited for) of one process (s); each run writes into a new folder."""
    index[0] += 1
    out = str(workdir / f"out{index[0]}")
    argv = [out if a == "{out}" else a for a in argv]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT)
    elapsed = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({done.returncode}):\n{done.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return elapsed, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=3, help="timed runs per command (default 3)")
    parser.add_argument(
        "--only", default="", help="comma-separated words: run the commands naming one"
    )
    parser.add_argument(
        "--data",
        type=Path,
        default=Path(os.environ.get("NANOSTAGE_DATA", ROOT.parent / "shared" / "data")),
        help="folder holding emps/DATA_EMPS.mat",
    )
    parser.add_argument(
        "--compare",
        metavar="PYTHON",
        default=None,
        help="another checkout's interpreter (e.g. ../main/.venv/bin/python): each command "
        "runs alternately with it and with this one, so both meet the same load",
    )
    args = parser.parse_args()
    words = [w for w in args.only.split(",") if w]
    pythons = [sys.executable] + ([args.compare] if args.compare else [])
    counter = [0]
    rows = []  # (name, target, {python: [times]})
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for index, (name, target, _) in enumerate(commands(args.data)):
            if words and target is not None and not any(w in name for w in words):
                continue
            argvs = {}
            for py in pythons:
                _use(py)
                argvs[py] = commands(args.data)[index][2]
            if argvs[pythons[0]] is None:
                rows.append((name, target, None, None))
                continue
            for py in pythons:
                run_once(argvs[py], work, counter)  # warm-up: numba cache, file cache
            times: dict[str, list[float]] = {py: [] for py in pythons}
            cpus: dict[str, list[float]] = {py: [] for py in pythons}
            for _ in range(args.runs):
                for py in pythons:
                    wall, cpu = run_once(argvs[py], work, counter)
                    times[py].append(wall)
                    cpus[py].append(cpu)
            rows.append((name, target, times, cpus))
    numpy_s = {py: min(rows[1][2][py]) for py in pythons}
    print(
        f"warm wall time per process, best (worst) of {args.runs} after one warm-up; cpu: "
        "the least user + sys time of a run (the process and its workers)"
    )
    for py in pythons:
        print(f"  {'this' if py == sys.executable else 'other'}: {py}")
    head = f"{'command':<28} {'best s':>7} {'worst s':>7} {'cpu s':>6} {'x numpy':>8}"
    if args.compare:
        head += f" {'other s':>8} {'cpu s':>6} {'other/this':>10}"
    print(head + f" {'target':>7}")
    this = pythons[0]
    for name, target, times, *cpus in rows:
        if times is None:
            print(f"{name:<28} skipped: no {_emps(args.data)}")
            continue
        best, worst, cpu = min(times[this]), max(times[this]), min(cpus[0][this])
        line = f"{name:<28} {best:7.2f} {worst:7.2f} {cpu:6.2f} {best / numpy_s[this]:8.1f}"
        if args.compare:
            other = min(times[args.compare])
            line += f" {other:8.2f} {min(cpus[0][args.compare]):6.2f} {other / best:10.2f}"
        if target is not None:
            line += f" <= {target:g} s: {'met' if best <= target else 'NOT met'}"
        print(line)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
