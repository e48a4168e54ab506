"""Where a warm ``nanostage simulate --duration-s 4`` spends its wall time, phase by phase.

Each run is a fresh process (``python THIS --child simulate ...``) that runs
``nanostage.cli.main`` with a few of its functions wrapped to note the moment (on the
clock of the process's start, from ``/proc``) at which each phase ends. The command
process's phases, one after the other:

- ``start``: the interpreter, numpy, ``nanostage.cli`` and the parser;
- ``numba``: numba's import with ``nanostage.sim`` (the figure process forks at its end
  and imports matplotlib from there on);
- ``design``: the stages, SciPy's ``linalg`` and the observer's discretisation;
- ``kernels+loop``: numba's set-up at the first cached-kernel load, the kernels, the loop
  (the run's envelope then goes to the figure process);
- ``trace+summary``: the trace's last rows and summary.json, beside the figure.

Beside them: ``matplotlib`` (its import in the figure process, from the fork), ``idle``
(the figure process waiting for the run's envelope; negative: the envelope waited for
matplotlib), ``figure`` (the loop's end to the PNG rendered in the figure process),
``waited`` (the command waiting for it), ``main`` (``nanostage.cli.main`` done) and
``process`` (the whole process as ``bench_commands.py`` times it: interpreter start and
end included). The best of ``--runs`` warm runs is printed for each, with the load.
Linux only (``/proc``). Run: ``.venv/bin/python benchmarks/bench_simulate_startup.py
[--runs 5]``.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _since_start() -> float:
    """Seconds since this process started (``/proc/self/stat`` field 22, in clock ticks)."""
    with open("/proc/self/stat") as f:
        ticks = int(f.read().rsplit(")", 1)[1].split()[19])
    with open("/proc/uptime") as f:
        up = float(f.read().split()[0])
    return up - ticks / os.sysconf("SC_CLK_TCK")


_OFFSET = 0.0


def _note(what: str) -> None:
    print(f"@ {time.perf_counter() + _OFFSET:.4f} {what}", file=sys.stderr, flush=True)


def _rendered(job):
    # the figure process's job (module level: it is pickled by name)
    png = _RENDER(job)
    _note("rendered")
    return png


def _loaded():
    # the figure process's first job
    _LOAD()
    _note("matplotlib")


def _child(argv: list[str]) -> int:
    global _OFFSET, _RENDER, _LOAD
    # the offset of perf_counter against the process start, read once (ticks are coarse:
    # 10 ms), so that every note is on one clock
    _OFFSET = _since_start() - time.perf_counter()

    import contextlib

    from nanostage import cli
    from nanostage.cli import _figures, _reproduce

    _note("start")
    figure_process = _figures.figure_process

    @contextlib.contextmanager
    def forked():
        _note("numba")
        with figure_process() as figures:
            yield figures

    _figures.figure_process = forked
    load_compensator = _reproduce.load_compensator

    def designed(*args):
        observer = load_compensator(*args)
        _note("design")
        return observer

    _reproduce.load_compensator = designed
    _RENDER, _LOAD = _figures.render_png, _figures.load_matplotlib
    _figures.render_png, _figures.load_matplotlib = _rendered, _loaded
    render = _figures.FigureProcess.render

    def rendering(self, *args, **kwargs):
        _note("kernels+loop")
        return render(self, *args, **kwargs)

    _figures.FigureProcess.render = rendering
    write = _figures.FigureProcess.write

    def written(pending, path, shown):
        _note("trace+summary")
        done = write(pending, path, shown)
        _note("end")
        return done

    _figures.FigureProcess.write = staticmethod(written)
    sys.argv = ["nanostage", *argv]
    return cli.run()  # as the program: it ends the process (os._exit) when done


_RENDER = _LOAD = None

#: the phases of the command process, in order (each ends at its note)
PHASES = ("start", "numba", "design", "kernels+loop", "trace+summary")


def _run(argv: list[str]) -> dict[str, float]:
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, __file__, "--child", *argv], capture_output=True, text=True
    )
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(done.stderr)
    at = {}
    for line in done.stderr.splitlines():
        m = re.match(r"@ ([\d.]+) (.+)", line)
        if m:
            at[m.group(2)] = float(m.group(1))
    spans = {}
    last = 0.0
    for phase in PHASES:
        spans[phase] = at[phase] - last
        last = at[phase]
    spans["matplotlib"] = at["matplotlib"] - at["numba"]
    spans["idle"] = at["kernels+loop"] - at["matplotlib"]
    spans["figure"] = at["rendered"] - at["kernels+loop"]
    spans["waited"] = at["end"] - at["trace+summary"]
    spans["main"] = at["end"]
    spans["process"] = wall
    return spans


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        sys.exit(_child(sys.argv[2:]))
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="timed runs (default 5)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        argv = ["simulate", "--duration-s", "4", "--out"]
        _run([*argv, str(Path(tmp) / "warm")])
        runs = [_run([*argv, str(Path(tmp) / f"out{i}")]) for i in range(args.runs)]
    print(f"nanostage simulate --duration-s 4, best of {args.runs} warm runs (s)")
    for phase in (*PHASES, "matplotlib", "idle", "figure", "waited", "main", "process"):
        values = [r[phase] for r in runs]
        print(f"  {phase:<14} {min(values):6.3f}  (worst {max(values):.3f})")
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
