"""The figure process of ``nanostage simulate`` (``nanostage.cli._figures``) and the
streamed run's ``on_end`` hook it is fed from.

What must hold (issue 13: the figure drawn beside the compute, nothing else changed):
the PNG is byte for byte the one matplotlib renders in this process; a worker that fails
or dies ends the command in one line, exit 2, nothing written, no process left behind;
the trace is the same bytes with the hook as without it, and a failing hook leaves no
trace file; the envelope's extremes are the ones its former loop picked; the program
ends with its exit status without the interpreter's teardown, except under a profiler.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from nanostage import PID, Stage, sine
from nanostage.cli import _figures, _simulate, main, run
from nanostage.sim import simulate_to
from nanostage.sim.plot import draw_tracking

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc, fork")


def _children() -> list[int]:
    """Processes whose parent is this one, zombies included (from /proc)."""
    mine = os.getpid()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:  # ended meanwhile
            continue
        if int(stat.rsplit(")", 1)[1].split()[1]) == mine:
            found.append(int(entry.name))
    return found


def _figure(n: int):
    # a tracking plot of n samples of a sine: the kind of figure simulate sends over
    t = np.linspace(0.0, 2.0, n)
    r = 2e-6 * np.sin(2 * np.pi * 0.5 * t)
    signals = {"reference": (t, r), "measured_position": (t, 0.99 * r), "error": (t, 0.01 * r)}
    return draw_tracking(signals, "a sine", metric_start=1.0, nrmse_percent=0.5)


def _fail():
    raise ValueError("drawing failed: a message from the figure process")


def _die():
    os.kill(os.getpid(), signal.SIGKILL)


def _killed_figure(*args):
    _die()


def test_the_figure_process_sends_the_bytes_matplotlib_renders_here(tmp_path):
    # reference: the same figure saved by matplotlib in this process (fig.savefig)
    here = tmp_path / "here.png"
    _figure(3000).savefig(here, dpi=110)
    with _figures.figure_process() as figures:
        assert len(_children()) == 1
        pending = figures.render(_figure, 3000)
        figures.write(pending, tmp_path / "there.png", "there.png")
    assert (tmp_path / "there.png").read_bytes() == here.read_bytes()
    assert _children() == []  # joined on the way out: no zombie


def test_without_fork_the_figure_renders_in_this_process(tmp_path):
    here = tmp_path / "here.png"
    _figure(500).savefig(here, dpi=110)
    figures = _figures.FigureProcess(None)
    figures.write(figures.render(_figure, 500), tmp_path / "same.png", "same.png")
    assert (tmp_path / "same.png").read_bytes() == here.read_bytes()


def test_an_error_in_the_figure_process_reaches_the_caller(tmp_path):
    with pytest.raises(ValueError, match="a message from the figure process"):
        with _figures.figure_process() as figures:
            figures.write(figures.render(_fail), tmp_path / "x.png", "x.png")
    assert _children() == [] and not (tmp_path / "x.png").exists()


def _simulate_argv(out: Path) -> list[str]:
    return ["simulate", "--duration-s", "0.2", "--out", str(out)]


def test_simulate_whose_figure_process_dies_fails_in_one_line(tmp_path, monkeypatch, capsys):
    # the job's function is pickled by name: a module-level one that kills its process
    monkeypatch.setattr(_simulate, "_tracking_figure", _killed_figure)
    out = tmp_path / "out"
    assert main(_simulate_argv(out)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("nanostage: error: cannot write ")
    assert "figure process ended before it drew tracking.png" in err
    # nothing written, no staging folder, no process left
    assert list(tmp_path.iterdir()) == [] and _children() == []


def test_simulate_refusing_its_input_after_the_fork_leaves_no_process(tmp_path, capsys):
    # --trace-rate is checked against the stage's control rate, after the figure process
    # is forked
    out = tmp_path / "out"
    assert main([*_simulate_argv(out), "--trace-rate", "1e7"]) == 2
    assert "--trace-rate must be in (0, 6250] Hz" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [] and _children() == []


def test_simulate_on_a_pipe_prints_its_lines_once(tmp_path):
    # the figure process inherits this one's buffered standard output: it must not write
    # it out a second time when it ends
    done = subprocess.run(
        [sys.executable, "-m", "nanostage.cli", *_simulate_argv(tmp_path / "out")],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 2 and lines[1].startswith("wrote "), done.stdout
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "run.json",
        "summary.json",
        "trace.csv",
        "tracking.png",
    ]


def _run(trace, on_end=None):
    stage = Stage.default()
    ref = sine(2e-6, 0.5, 0.3, stage.control_rate)
    pid = PID.for_stage(stage, 80.0)
    # chunks of 500 periods: the last chunk's rows are the ones written after on_end
    return simulate_to(trace, stage, ref, pid, None, chunk_samples=500, on_end=on_end)


def test_on_end_comes_before_the_last_rows_and_changes_no_byte(tmp_path):
    plain = _run(tmp_path / "plain.csv")
    seen = []

    def on_end(result):
        # the trace is not under its name yet; its result is the one returned
        seen.append((result, (tmp_path / "hooked.csv").exists()))

    hooked = _run(tmp_path / "hooked.csv", on_end)
    assert len(seen) == 1 and seen[0] == (hooked, False)
    assert (tmp_path / "hooked.csv").read_bytes() == (tmp_path / "plain.csv").read_bytes()
    assert hooked.summary() == plain.summary()
    for name, (t, v) in plain.envelope.items():
        assert np.array_equal(t, hooked.envelope[name][0])
        assert np.array_equal(v, hooked.envelope[name][1])


def test_a_failing_on_end_leaves_no_trace(tmp_path):
    def on_end(result):
        raise RuntimeError("the caller gave up")

    with pytest.raises(RuntimeError, match="gave up"):
        _run(tmp_path / "trace.csv", on_end)
    assert list(tmp_path.iterdir()) == []


def test_the_program_returns_under_a_profiler(monkeypatch, capsys):
    # without a profiler run() ends the process (os._exit: the other tests' subprocesses
    # check its statuses); under one it returns, so the profiler can write its data
    monkeypatch.setattr(sys, "argv", ["nanostage", "simulate", "--compensator", "xx"])
    sys.setprofile(lambda *a: None)
    try:
        status = run()
    finally:
        sys.setprofile(None)
    assert status == 2
    assert "invalid choice: 'xx'" in capsys.readouterr().err


def _extremes_loop(v, size):
    # the obvious twin (the loop the streamed envelope ran before): per run, the indices
    # of numpy's argmin and argmax, ascending, once each
    keep = []
    for lo in range(0, v.size, size):
        seg = v[lo : lo + size]
        keep += sorted({lo + int(seg.argmin()), lo + int(seg.argmax())})
    return np.asarray(keep, dtype=np.int64)


@pytest.mark.parametrize("size", [1, 2, 3, 13, 50])
def test_the_envelope_s_extremes_are_its_loop_s(size):
    from nanostage.sim.stream import _bucket_extremes

    rng = np.random.default_rng(size)
    for m in (1, 2, 5, 13, 26, 1001):
        for kind in ("plain", "ties", "nan"):
            v = rng.standard_normal(m)
            if kind == "ties":
                v = np.round(v)  # equal values: the first one is numpy's argmin/argmax
            elif kind == "nan":
                v[rng.integers(0, m, 2)] = np.nan
            got = _bucket_extremes(v, size)
            assert got.dtype == np.int64
            assert np.array_equal(got, _extremes_loop(v, size)), (m, kind)
