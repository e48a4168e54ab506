"""Runs killed at random moments (SIGKILL, SIGINT, SIGTERM) leave either the old output
folder or the whole new one, never a mix, and no staging folder after the next run; SIGINT
and SIGTERM end the run in one line with exit 130 / 143 within 2 s.

30 seeded trials of `simulate` and 3 of `reproduce`, each started over a folder a previous
run published, each sent one signal at a moment drawn over the run's measured duration.
"""

from __future__ import annotations

import json
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

SIMULATE = ["simulate", "--duration-s", "0.5", "--observer", "kalman"]
REPRODUCE = ["reproduce", "--workers", "2", "--beside", "none"]  # one stage: the time budget
SIGNALS = (signal.SIGKILL, signal.SIGINT, signal.SIGTERM)
EXPECTED_STATUS = {signal.SIGKILL: -9, signal.SIGINT: 130, signal.SIGTERM: 143}
# the interpreter's own start-up (before nanostage.cli.main installs its handlers: about
# 0.1 s here, `python -X importtime -m nanostage.cli --version`) keeps Python's default
# signal behaviour; the moments are drawn after it
STARTUP_S = 0.3


def _start(args: list[str], out: Path, seed: int) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "nanostage.cli", *args, "--seed", str(seed), "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finished(args: list[str], out: Path, seed: int) -> float:
    t0 = time.perf_counter()
    proc = _start(args, out, seed)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    return time.perf_counter() - t0


def _snapshot(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(out.iterdir())}


def _trials(tmp_path: Path, args: list[str], n: int, seed: int) -> None:
    rng = random.Random(seed)
    out = tmp_path / "out"
    duration = _finished(args, out, 1)  # the folder every trial starts over
    old = _snapshot(out)
    outcomes = {"old": 0, "new": 0}
    for trial in range(n):
        sig = SIGNALS[trial % 3]
        proc = _start(args, out, 2)
        time.sleep(rng.uniform(STARTUP_S, 1.1 * duration))
        sent = time.perf_counter()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        elapsed = time.perf_counter() - sent
        # the program's messages, without the command's progress lines ("reproduce 5/56")
        err = "".join(x for x in err.splitlines(keepends=True) if not x.startswith(args[0]))
        if "Traceback" in err:
            pytest.fail(f"trial {trial}, {sig!r}, status {proc.returncode}:\n{err}")
        if proc.returncode != 0:  # the signal landed before the run ended
            assert proc.returncode == EXPECTED_STATUS[sig], (trial, sig, proc.returncode, err)
            if sig != signal.SIGKILL:
                assert err.count("\n") == 1 and elapsed < 2.0, (trial, err, elapsed)
        now = _snapshot(out)
        if now == old:
            outcomes["old"] += 1
        else:
            # the whole new folder: every file of the old one, each new run's own
            assert set(now) == set(old), (trial, sorted(now))
            assert json.loads(now["summary.json"])["seed"] == 2
            outcomes["new"] += 1
            old = now
        # SIGINT and SIGTERM clean up their own staging (a SIGKILLed run's waits for the
        # next run that gets as far as staging)
        own = [p.name for p in tmp_path.iterdir() if f".staging.{proc.pid}." in p.name]
        if sig != signal.SIGKILL:
            assert own == [], (trial, sig, own)
    # the next run removes what SIGKILL left behind
    _finished(args, out, 3)
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
    assert outcomes["old"] > 0, outcomes


@pytest.mark.serial
def test_simulate_killed_at_random_moments(tmp_path):
    _trials(tmp_path, SIMULATE, 15, seed=11)


@pytest.mark.slow
@pytest.mark.serial
def test_reproduce_killed_at_random_moments(tmp_path):
    _trials(tmp_path, REPRODUCE, 3, seed=12)
