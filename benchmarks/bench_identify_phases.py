"""Where the wall time of ``nanostage identify`` on the EMPS log goes, by its progress lines.

Runs the command of ``benchmarks/bench_commands.py`` (EMPS, LuGre, split validation) as a
process, warm, and stamps each line it prints on standard error (``identify: IDIM-LS``,
``observer and RTS smoother``, each fit, ``figures and report``) with the time since the
start; the last row is the process's end, with the CPU time (user + system) of the
command and every process it started. Each phase runs from its line to the next. The
best of ``--runs`` runs (by total wall time) is printed; with ``--compare PYTHON``
another checkout's install runs alternately, under the same load.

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


def timeline(python: str, data: Path, out: Path) -> tuple[list[tuple[float, str]], float]:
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
        argv, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, cwd=ROOT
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
    args = parser.parse_args()
    pythons = [sys.executable] + ([args.compare] if args.compare else [])
    best: dict[str, tuple[list[tuple[float, str]], float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for py in pythons:
            timeline(py, args.data, Path(tmp) / "warm")  # numba cache, file cache
        for run in range(args.runs):
            for py in pythons:
                rows, cpu = timeline(py, args.data, Path(tmp) / f"run{run}{len(best)}")
                if py not in best or rows[-1][0] < best[py][0][-1][0]:
                    best[py] = (rows, cpu)
    for py in pythons:
        rows, cpu = best[py]
        print(f"{'this' if py == sys.executable else 'other'}: {py}, best of {args.runs}")
        for i, (t, text) in enumerate(rows):
            span = f"{rows[i + 1][0] - t:6.2f} s" if i + 1 < len(rows) else ""
            print(f"  {t:6.2f}  {text:<44} {span}")
        print(f"  CPU time of the command and its processes: {cpu:.2f} s")
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
