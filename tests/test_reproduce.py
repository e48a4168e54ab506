"""``nanostage reproduce`` and ``tune`` end to end: files, tables, determinism, bad input."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from nanostage import presets
from nanostage.cli import main
from nanostage.studies.paper import paper_runs, run_paper

SINE_COLUMNS = [
    "frequency_hz",
    "amplitude_nm",
    "controller",
    "nrmse_percent",
    "rms_error_nm",
    "peak_error_nm",
]
LINEAR_COLUMNS = [
    "controller",
    "nrmse_percent",
    "rms_error_nm",
    "peak_error_nm",
    "peak_to_reversal_s",
    "stable",
]


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    path = tmp_path_factory.mktemp("rep") / "out"
    assert main(["reproduce", "--out", str(path)]) == 0
    return path


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_tables_have_the_paper_grid(out):
    sine = _rows(out / "sine_nrmse.csv")
    assert list(sine[0]) == SINE_COLUMNS and len(sine) == 24
    grid = {(float(r["frequency_hz"]), float(r["amplitude_nm"])) for r in sine}
    assert grid == {(f, a) for f in (0.5, 1.0, 1.5) for a in (1000.0, 2000.0, 5000.0, 10000.0)}
    assert {r["controller"] for r in sine} == {"pid", "pid+kf"}
    linear = _rows(out / "linear.csv")
    assert list(linear[0]) == LINEAR_COLUMNS
    assert [r["controller"] for r in linear] == ["pid", "pid+kf", "pid+kf-adaptive"]


def test_figures_report_and_summary(out):
    for name in (
        "fig03_trajectory",
        "fig04_sine_pid",
        "fig05_sine_kf",
        "fig06_nrmse_pid",
        "fig07_nrmse_kf",
        "fig08_linear_pid",
        "fig09_linear_kf",
        "fig10_linear_kf_adaptive",
        "friction_sine",
        "friction_linear",
        "constant_r_study",
    ):
        assert (out / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    html = (out / "report.html").read_text()
    assert "8.42" in html and "0.56" in html and "data:image/png;base64," in html
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "nanostage_version",
        "sine_0p5hz_2000nm_nrmse_percent",
        "sine_0p5hz_2000nm_ratio",
        "linear_ratio_adaptive_r",
        "comparison_with_paper",
        "stage",
        "constant_r_study",
    ):
        assert key in summary, key
    sine = {
        (float(r["frequency_hz"]), float(r["amplitude_nm"]), r["controller"]): float(
            r["nrmse_percent"]
        )
        for r in _rows(out / "sine_nrmse.csv")
    }
    ratio = sine[(0.5, 2000.0, "pid")] / sine[(0.5, 2000.0, "pid+kf")]
    assert summary["sine_0p5hz_2000nm_ratio"] == pytest.approx(ratio, rel=1e-5)
    assert not list(out.parent.glob(".*staging*"))


def test_default_and_calibrated_stage_side_by_side_with_their_verdict_counts(out):
    # issue 14: the default and the paper-calibrated stage, each with its verdicts
    from nanostage.studies.paper.data import PAPER_RESULTS

    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["stages"]) == ["default", "paper-calibrated"]
    for name, side in summary["stages"].items():
        counts = {"reproduced": 0, "partly": 0, "not_reproduced": 0}
        for row in side["comparison_with_paper"]:
            counts[row["verdict"].replace(" ", "_")] += 1
        assert side["verdicts"] == counts, name
        assert sum(counts.values()) == len(PAPER_RESULTS)
    assert summary["verdicts"] == summary["stages"]["default"]["verdicts"]
    calibrated = summary["stages"]["paper-calibrated"]
    stage, pid = presets.load("paper-calibrated")
    assert calibrated["bandwidth_hz"] == pid["bandwidth_hz"]
    assert calibrated["stage"] == json.loads(json.dumps(stage.to_dict()))
    html = (out / "report.html").read_text()
    assert "verdict (paper-calibrated)" in html and 'id="sine-table-paper-calibrated"' in html


def test_same_seed_same_results_whatever_the_workers():
    # bit for bit: the run order and the number of processes change nothing
    a = run_paper(workers=1)
    b = run_paper(workers=2)
    for x, y in zip(a.outcomes, b.outcomes, strict=True):
        assert x.spec == y.spec
        assert x.nrmse_percent == y.nrmse_percent and x.peak_error_nm == y.peak_error_nm
    assert len(a.outcomes) == len(paper_runs()) == 27
    np.testing.assert_array_equal(
        a.result("linear", "pid+kf").measured_position,
        b.result("linear", "pid+kf").measured_position,
    )


def test_an_executor_gives_the_same_results_as_the_local_pool():
    # parallel_map takes any concurrent.futures.Executor (a Dask client's on a cluster)
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(2) as pool:
        a = run_paper(executor=pool)
    b = run_paper(workers=1)
    assert [o.nrmse_percent for o in a.outcomes] == [o.nrmse_percent for o in b.outcomes]


def test_python_reproduce_writes_what_the_cli_writes(out, tmp_path):
    import nanostage

    dest = tmp_path / "py"
    from nanostage.studies import side_from_preset

    done = nanostage.reproduce(out=dest, others=(side_from_preset("paper-calibrated"),))
    # the same run twice: every file byte for byte but run.json (time of publishing, wall
    # times), the report and the figures included
    assert sorted(p.name for p in dest.iterdir()) == sorted(p.name for p in out.iterdir())
    for path in sorted(dest.iterdir()):
        if path.name != "run.json":
            assert path.read_bytes() == (out / path.name).read_bytes(), path.name
    py = json.loads((dest / "summary.json").read_text())
    assert py == json.loads(json.dumps(done.summary, default=str))


def test_plant_is_simulated_and_the_controller_built_on_the_stage(tmp_path):
    # a heavier plant than the nominal stage: the PID is the nominal one, the runs differ
    from nanostage import Stage

    nominal = Stage.default()
    heavy = nominal.replace(mass=1.5 * nominal.mass)
    plant_file = tmp_path / "plant.toml"
    heavy.to_toml(plant_file)
    dest = tmp_path / "plant-run"
    assert (
        main(
            [
                "reproduce",
                "--plant",
                str(plant_file),
                "--workers",
                "1",
                "--beside",
                "none",
                "--out",
                str(dest),
            ]
        )
        == 0
    )
    summary = json.loads((dest / "summary.json").read_text())
    assert summary["stage"] == json.loads(json.dumps(nominal.to_dict()))
    assert summary["plant"]["mass"] == heavy.mass
    rep = run_paper(nominal, workers=1)
    assert summary["controller"]["kp"] == rep.pid.kp
    assert summary["sine_0p5hz_2000nm_nrmse_percent"]["pid"] != rep.nrmse("sine", "pid", 0.5, 2e-6)


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "nanostage.cli", *args], capture_output=True, text=True
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[observer]\nQ = [1, 2, 3]\nR = 1.0\n", "Q must be 4"),
        ("[observer]\nQ = [1, 2, 3, 4]\nR = -1.0\n", "R must be > 0"),
        ("[observer]\nQ = [1, 2, 3, 4]\nR = 1.0\ncolour = 2\n", "unknown key"),
        ("Q = [", "not valid TOML"),
    ],
)
def test_malformed_observer_config_exits_2_and_writes_nothing(tmp_path, text, message):
    cfg = tmp_path / "observer.toml"
    cfg.write_text(text)
    dest = tmp_path / "never"
    proc = _cli("reproduce", "--observer-config", str(cfg), "--out", str(dest))
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and proc.stderr.count("\n") == 1
    assert "Traceback" not in proc.stderr and not dest.exists()


def test_missing_observer_config_and_unwritable_out_exit_2(tmp_path):
    proc = _cli("reproduce", "--observer-config", str(tmp_path / "none.toml"))
    assert proc.returncode == 2 and "--observer-config" in proc.stderr
    blocker = tmp_path / "file"
    blocker.write_text("x")
    proc = _cli(
        "tune", "--budget", "1", "--trajectories", "sine-grid", "--out", str(blocker / "sub")
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert blocker.read_text() == "x"


def test_a_run_failing_half_way_leaves_nothing_under_the_final_name(tmp_path, monkeypatch):
    import nanostage.studies.suite as suite

    def boom(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(suite, "write_page", boom)
    dest = tmp_path / "half"
    assert main(["reproduce", "--workers", "1", "--beside", "none", "--out", str(dest)]) == 2
    assert not dest.exists()
    assert not list(tmp_path.glob(".*"))


def test_tune_writes_a_config_that_simulate_and_reproduce_load(tmp_path):
    dest = tmp_path / "tuned"
    assert main(["tune", "--trajectories", "sine-grid", "--budget", "3", "--out", str(dest)]) == 0
    record = json.loads((dest / "tune.json").read_text())
    assert len(record["history"]) == 3
    assert (dest / "convergence.png").stat().st_size > 5000
    sim = tmp_path / "sim"
    assert (
        main(
            [
                "simulate",
                "--observer-config",
                str(dest / "observer.toml"),
                "--duration-s",
                "0.5",
                "--out",
                str(sim),
            ]
        )
        == 0
    )
    assert json.loads((sim / "summary.json").read_text())["stable"] is True
