"""Where the wall time of ``nanostage identify`` on the EMPS log goes, by its progress lines.

Runs the command of ``benchmarks/bench_commands.py`` (EMPS, LuGre, split validation) as a
process, warm, and stamps each line it prints on standard error (``identify: IDIM-LS``,
``observer and RTS smoother``, each fit, ``figures and report``) with the time since the
start; the last row is the process's end, with the CPU time (user + system) of the
command and every process it started. Each phase runs from its line to the next. The
best of ``--runs`` runs (by total wall time) is printed, with the mean CPU time of all
runs; with ``--compare PYTHON`` another checkout's install runs alternately, under the same
load, and with ``--compare-env VAR=VALUE`` this install runs alternately with that
variable added to its environment.

Run: ``.venv/bin/python benchmarks/bench_identify_phases.py [--runs 3] [--compare
../main/.venv/bin/python]`` (the data: ``--data DIR`` or ``NANOSTAGE_DATA``, default
``../shared/data``).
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_commands import ROOT, commands


def timeline(
    python: str, data: Path, out: Path, env: dict | None = None
) -> tuple[list[tuple[float, str]], float]:
    """``([(seconds, progress line)], cpu seconds)`` of one run of the command."""
    import bench_commands

    bench_commands._use(python)
    argv = dict((name, a) for name, _, a in commands(data))["identify EMPS (lugre)"]
    if argv is None:
        raise SystemExit(f"no EMPS log under {data}")
    argv = [str(out) if a == "{out}" else a for a in argv]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        argv,
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        cwd=ROOT,
        env=None if env is None else {**os.environ, **env},
    )
    rows = [(0.0, "start: interpreter, imports, the log")]
    for line in proc.stderr:
        if line.startswith("identify: "):
            rows.append((time.perf_counter() - t0, line[len("identify: ") :].strip()))
    if proc.wait() != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({proc.returncode})")
    rows.append((time.perf_counter() - t0, "end of the process"))
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return rows, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=3, help="timed runs (default 3)")
    parser.add_argument(
        "--data",
        type=Path,
        default=Path(os.environ.get("NANOSTAGE_DATA", ROOT.parent / "shared" / "data")),
        help="folder holding emps/DATA_EMPS.mat",
    )
    parser.add_argument(
        "--compare", metavar="PYTHON", default=None, help="another checkout's interpreter"
    )
    parser.add_argument(
        "--compare-env",
        metavar="VAR=VALUE",
        default=None,
        help="run this install alternately with VAR=VALUE in its environment",
    )
    args = parser.parse_args()
    # (label, interpreter, extra environment)
    setups = [("this", sys.executable, None)]
    if args.compare:
        setups.append((f"other: {args.compare}", args.compare, None))
    if args.compare_env:
        var, _, value = args.compare_env.partition("=")
        setups.append((f"this with {var}={value}", sys.executable, {var: value}))
    best: dict[str, tuple[list[tuple[float, str]], float]] = {}
    cpus: dict[str, list[float]] = {label: [] for label, _, _ in setups}
    with tempfile.TemporaryDirectory() as tmp:
        for _, py, env in setups:
            timeline(py, args.data, Path(tmp) / "warm", env)  # numba cache, file cache
        for run in range(args.runs):
            for i, (label, py, env) in enumerate(setups):
                rows, cpu = timeline(py, args.data, Path(tmp) / f"run{run}-{i}", env)
                cpus[label].append(cpu)
                if label not in best or rows[-1][0] < best[label][0][-1][0]:
                    best[label] = (rows, cpu)
    for label, py, _ in setups:
        rows, cpu = best[label]
        print(f"{label} ({py}), best of {args.runs}")
        for i, (t, text) in enumerate(rows):
            span = f"{rows[i + 1][0] - t:6.2f} s" if i + 1 < len(rows) else ""
            print(f"  {t:6.2f}  {text:<44} {span}")
        mean = sum(cpus[label]) / len(cpus[label])
        print(
            f"  CPU time of the command and its processes: {cpu:.2f} s "
            f"(mean of all runs {mean:.2f} s)"
        )
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
