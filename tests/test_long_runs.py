"""Long runs: the chunked loop is the single run bit for bit, the streamed trace and
metrics are the in-memory ones, and every limit is refused up front by name."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from nanostage import PID, KalmanFrictionObserver, Stage, simulate
from nanostage.friction import LuGre
from nanostage.sim import MAX_RESULT_SAMPLES, SIGNALS, simulate_to
from nanostage.trajectory import move_duration, point_to_point, sine


def _noisy_stage() -> Stage:
    # every block that carries state across a chunk boundary: delay line, force and
    # sensor noise draws, ripple, offset, LuGre's bristle state, observer, PID
    return Stage(
        mass=10.0,
        force_constant=10.0,
        friction=LuGre(1.25e5, 300.0, 2.0, 0.2, 0.25, 1e-4),
        sensor_noise=0.3e-9,
        force_noise=2e-3,
        measurement_delay=3,
        substeps=2,
        offset_current=1e-3,
        ripple_amplitude=5e-3,
        ripple_period=1e-6,
    )


@pytest.mark.parametrize("chunk", [1, 777, 2**17])
def test_chunked_run_is_the_single_run_bit_for_bit(chunk):
    stage = _noisy_stage()
    ref = sine(2e-6, 1.0, 0.4, stage.control_rate)
    pid = PID.for_stage(stage, 80.0)
    obs = KalmanFrictionObserver.paper(stage, adaptive=True)
    whole = simulate(stage, ref, pid, obs, seed=5)
    chunks = []
    run = simulate_to(chunks.append, stage, ref, pid, obs, seed=5, chunk_samples=chunk)
    assert run.samples == whole.t.size == 2500
    for name in SIGNALS:
        got = np.concatenate([c[name] for c in chunks])
        assert np.array_equal(got, getattr(whole, name)), name


def test_streamed_metrics_and_verdicts_are_the_in_memory_ones():
    stage = Stage.default()
    ref = sine(2e-6, 0.5, 4.0, stage.control_rate)
    pid = PID.for_stage(stage)
    whole = simulate(stage, ref, pid, metric_start=2.0)
    run = simulate_to(None, stage, ref, pid, metric_start=2.0, chunk_samples=1000)
    v = run.verdicts
    # NRMSE by chunk-merged moments (Chan et al.) against np.var: equal to rounding
    assert v.nrmse_percent == pytest.approx(whole.nrmse(2.0), rel=1e-12)
    assert v.rms_error == pytest.approx(whole.rms_error(2.0), rel=1e-12)
    assert v.peak_error == whole.peak_error(2.0)
    assert (run.limit_cycle, run.tracking) == (whole.limit_cycle, whole.tracking)
    assert v.error_reversals == whole.verdicts().error_reversals


def test_a_coarse_reference_simulates_the_same_as_one_at_the_control_rate():
    # the loop evaluates the exact closed form at the control instants
    stage = Stage.default()
    pid = PID.for_stage(stage)
    fine = point_to_point(2e-5, 4e-4, 2e-3, 3e-4, stage.control_rate, dwell=0.1)
    coarse = point_to_point(2e-5, 4e-4, 2e-3, 3e-4, 100.0, dwell=0.1)
    a = simulate(stage, fine, pid)
    b = simulate(stage, coarse, pid, duration=float(fine.t[-1]))
    assert np.array_equal(a.measured_position, b.measured_position)
    assert move_duration(2e-5, 4e-4, 2e-3, 3e-4, dwell=0.1) == fine.duration


def test_trace_files_are_written_chunk_by_chunk_and_decimated(tmp_path):
    import pandas as pd

    stage = Stage.default()
    ref = sine(2e-6, 0.5, 0.5, stage.control_rate)
    pid = PID.for_stage(stage)
    whole = simulate(stage, ref, pid)
    whole.write_csv(tmp_path / "whole.csv")
    simulate_to(tmp_path / "full.csv", stage, ref, pid, chunk_samples=500)
    # byte for byte the in-memory writer's file
    assert (tmp_path / "full.csv").read_bytes() == (tmp_path / "whole.csv").read_bytes()
    run = simulate_to(tmp_path / "dec.parquet", stage, ref, pid, trace_rate=100.0)
    frame = pd.read_parquet(tmp_path / "dec.parquet")
    # every floor(6250 / 100) = 62nd period, exact samples
    assert run.trace_every == 62 and len(frame) == run.trace_rows == -(-3125 // 62)
    np.testing.assert_array_equal(frame["position_m"], whole.position[::62])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dec.parquet", "full.csv", "whole.csv"]


def test_run_limits_are_refused_before_anything_is_allocated(tmp_path):
    stage = Stage.default()
    pid = PID.for_stage(stage)
    # 700 s at 6.25 kHz: 4.4e6 periods, past what simulate keeps in memory
    ref = sine(2e-6, 0.5, 700.0, 10.0)
    with pytest.raises(ValueError, match=f"limit of {MAX_RESULT_SAMPLES}.*simulate_to"):
        simulate(stage, ref, pid)
    with pytest.raises(ValueError, match=r"exceeds the limit of 1e\+09"):
        simulate_to(None, stage, ref, pid, duration=1e6)
    with pytest.raises(ValueError, match=r"trace_rate must be in \(0, 6250\] Hz"):
        simulate_to(None, stage, ref, pid, trace_rate=1e4)
    with pytest.raises(ValueError, match=r"trace must end in .csv or .parquet"):
        simulate_to(tmp_path / "t.txt", stage, ref, pid)
    assert list(tmp_path.iterdir()) == []


def _cli(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "nanostage.cli", *argv], capture_output=True, text=True
    )


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        # the advertised bandwidth range was (0, 625]; the reachable one is [1.1e-103, 535.8]
        (["--bandwidth-hz", "625"], "--bandwidth-hz must be in [1.12e-103, 535.8] Hz"),
        (["--bandwidth-hz", "1e-300"], "--bandwidth-hz must be in [1.12e-103, 535.8] Hz"),
        (["--trajectory", "linear", "--max-jerk-nm-s3", "1e-300"], "--max-jerk-nm-s3"),
        (["--trajectory", "linear", "--distance-nm", "-inf"], "--distance-nm"),
        (["--bandwidth-hz", "-1e5"], "--bandwidth-hz"),
        (["--trajectory", "linear", "--distance-nm", "1e9"], "above the limit of 3600 s"),
        (
            [
                "--trajectory",
                "linear",
                "--distance-nm",
                "1.2e4",
                "--max-velocity-nm-s",
                "1",
                "--no-return",
            ],
            "--max-velocity-nm-s 1",
        ),
        (["--frequency-hz", "1e-300"], "--frequency-hz 1e-300"),
        (["--duration-s", "3601"], "--duration-s"),
        (["--trace-rate", "1e5"], "--trace-rate must be in (0, 6250] Hz"),
    ],
)
def test_cli_refuses_past_its_limits_in_one_line(tmp_path, argv, needle):
    out = tmp_path / "never"
    proc = _cli("simulate", *argv, "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and needle in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and not out.exists()


def test_cli_reads_negative_exponents_as_values(tmp_path):
    from nanostage.cli import main

    out = tmp_path / "neg"
    argv = [
        "simulate",
        "--trajectory",
        "linear",
        "--distance-nm",
        "-1e3",
        "--dwell-s",
        "0.05",
        "--no-trace",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["distance_nm"] == -1000.0 and summary["trace"] is None
    assert sorted(p.name for p in out.iterdir()) == ["run.json", "summary.json", "tracking.png"]


def test_cli_trace_rate_and_the_full_trace_agree(tmp_path):
    from nanostage.cli import main

    base = ["simulate", "--duration-s", "0.4", "--observer", "none"]
    assert main([*base, "--out", str(tmp_path / "full")]) == 0
    assert main([*base, "--trace-rate", "625", "--out", str(tmp_path / "dec")]) == 0
    full = np.loadtxt(tmp_path / "full" / "trace.csv", delimiter=",", skiprows=1)
    dec = np.loadtxt(tmp_path / "dec" / "trace.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(dec, full[::10])
    a = json.loads((tmp_path / "full" / "summary.json").read_text())
    b = json.loads((tmp_path / "dec" / "summary.json").read_text())
    # the metrics use every control period, whatever is written
    assert a["rms_error_nm"] == b["rms_error_nm"] and b["trace_rate_hz"] == 625.0
    assert a["limit_cycle"] is False and a["tracking"] is True
