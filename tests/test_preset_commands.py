"""``--preset paper-calibrated`` in analyze and compare, ``preset = ...`` in a sweep spec
(issue 14): the preset's stage and PID design (``PID.for_stage(stage, **pid)``,
:func:`nanostage.presets.load`) are the ones used, and a preset beside a stage is refused.

Each check compares the command's numbers with the same thing built directly from
``presets.load`` (the PID's gains, or a run of :func:`nanostage.simulate` with that PID),
never with a figure written here.

The preset has a structural mode, so its PID is the one ``PID.for_stage``'s mode rule
allows (the calibration searches only such designs: docs/calibration.md).
"""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor

import pytest

from nanostage import PID, Stage, presets, simulate
from nanostage.cli import main

PRESET = "paper-calibrated"


@pytest.fixture
def preset():
    """``(name, stage, pid)`` of the preset the commands are given."""
    stage, pid = presets.load(PRESET)
    return PRESET, stage, pid


def _options(pid: dict) -> dict:
    return {k: v for k, v in pid.items() if k != "bandwidth_hz"}


def _as_json(value):
    return json.loads(json.dumps(value))


def _refused_beside_a_stage(tmp_path, capsys, command: list[str]) -> None:
    """One line naming both options, exit 2, nothing written (house rule, HELPERS.md)."""
    toml = tmp_path / "stage.toml"
    Stage.default().to_toml(toml)
    dest = tmp_path / "never"
    capsys.readouterr()
    code = main([*command, "--preset", PRESET, "--stage", str(toml), "--out", str(dest)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert "--stage and --preset" in err and not dest.exists()


# -- analyze -------------------------------------------------------------------------------
def test_analyze_designs_the_pid_of_the_preset(tmp_path, preset):
    name, stage, pid = preset
    dest = tmp_path / "analysis"
    assert main(["analyze", "--preset", name, "--observer", "none", "--out", str(dest)]) == 0
    expected = PID.for_stage(stage, **pid)
    record = json.loads((dest / "analysis.json").read_text())
    assert record["preset"] == name
    assert record["bandwidth_hz"] == pid["bandwidth_hz"]
    assert record["pid_options"] == _options(pid)
    assert record["controller"]["kp"] == expected.kp
    assert record["controller"]["ki"] == expected.ki
    assert record["controller"]["kd"] == expected.kd
    # the loop is analysed on the preset's stage (no --plant)
    assert record["stage"] == record["analysed_on"] == _as_json(stage.to_dict())
    # an explicit --bandwidth-hz replaces the preset's crossover only
    other = tmp_path / "analysis-15"
    argv = ["analyze", "--preset", name, "--observer", "none", "--bandwidth-hz", "15"]
    assert main([*argv, "--out", str(other)]) == 0
    record = json.loads((other / "analysis.json").read_text())
    assert record["controller"]["kp"] == PID.for_stage(stage, 15.0, **_options(pid)).kp


def test_analyze_refuses_a_preset_beside_a_stage(tmp_path, capsys):
    _refused_beside_a_stage(tmp_path, capsys, ["analyze"])


# -- compare -------------------------------------------------------------------------------
def test_compare_runs_use_the_pid_of_the_preset(preset):
    """CompareStudy with the preset's pid_options: the NRMSE of the PID alone on one sine
    is that of simulate() with PID.for_stage(stage, **pid), run here directly."""
    from nanostage.studies._study import Setup
    from nanostage.studies.compare import CompareStudy
    from nanostage.studies.paper import data
    from nanostage.trajectory import sine

    _, stage, pid = preset
    expected = PID.for_stage(stage, **pid)
    f, a = 1.5, 1e-6
    options = _options(pid)
    setup = Setup(stage=stage, bandwidth_hz=pid["bandwidth_hz"], pid_options=options, workers=1)
    study = CompareStudy(compensators=("none",), trajectories=("sine-grid",), sines=((f, a),))
    (outcome,) = study.run(setup).outcomes
    periods = data.SINE_STARTUP_PERIODS + data.SINE_EVALUATED_PERIODS
    start = data.SINE_STARTUP_PERIODS / f
    ref = sine(a, f, periods / f, stage.control_rate)
    direct = simulate(stage, ref, expected, None, seed=0, metric_start=start)
    assert outcome.nrmse_percent == direct.nrmse(start)
    # without the options (the plain rule's integral ratio, no nonlinear gain) the run
    # differs: the options reach the PID
    plain = PID.for_stage(stage, pid["bandwidth_hz"])
    assert plain.ki != expected.ki
    assert simulate(stage, ref, plain, None, seed=0).nrmse(start) != outcome.nrmse_percent


def test_compare_cli_records_the_preset(tmp_path, preset):
    name, stage, pid = preset
    dest = tmp_path / "compare"
    argv = ["compare", "--preset", name, "--compensators", "none", "--trajectories"]
    assert main([*argv, "linear", "--workers", "1", "--out", str(dest)]) == 0
    summary = json.loads((dest / "summary.json").read_text())
    assert summary["preset"] == name and summary["bandwidth_hz"] == pid["bandwidth_hz"]
    assert summary["pid_options"] == _options(pid)
    assert summary["stage"] == _as_json(stage.to_dict())
    assert [r["compensator"] for r in summary["compare"]["rows"]] == ["none"]
    # the loop margins of the section are the preset PID's too (nanostage.analysis)
    from nanostage.analysis import analyze

    (loop,) = analyze(stage, PID.for_stage(stage, **pid), []).loops
    (row,) = summary["compare"]["loop_margins"]
    assert row["phase_margin_deg"] == pytest.approx(loop.metrics()["phase_margin_deg"], rel=1e-12)


def test_compare_refuses_a_preset_beside_a_stage(tmp_path, capsys):
    _refused_beside_a_stage(tmp_path, capsys, ["compare"])


# -- sweep ---------------------------------------------------------------------------------
SPEC = """
runs = 2
seed = 5
compensators = ["pid"]
{extra}
[trajectory]
kind = "sine"
amplitude_nm = 2000
frequency_hz = 5
duration_s = 0.2
"""


def _spec_file(tmp_path, extra: str):
    path = tmp_path / "spec.toml"
    path.write_text(SPEC.format(extra=extra))
    return path


def test_sweep_spec_preset_gives_the_nominal_stage_and_pid(tmp_path, preset):
    pytest.importorskip("pyarrow")
    from nanostage.studies import sweep

    name, stage, pid = preset
    spec = sweep.load(_spec_file(tmp_path, f'preset = "{name}"'))
    assert spec.preset == name and spec.stage == stage
    assert spec.bandwidth_hz == pid["bandwidth_hz"]
    assert dict(spec.pid_options) == _options(pid)
    # no uncertain parameter: each plant is the nominal stage, so run 0 is simulate()
    # with the preset's PID on the preset's stage, with the run's noise seed
    rows = sweep.run_batch(spec, 0).rows
    ref, end, start = spec.trajectories[0].build(stage.control_rate)
    seed = sweep.sampling.noise_seed(spec.seed, 0)
    expected = PID.for_stage(stage, **pid)
    direct = simulate(stage, ref, expected, None, seed=seed, duration=end, metric_start=start)
    assert rows["nrmse_percent"][0] == direct.nrmse(start)
    # bandwidth_hz beside it replaces the crossover only
    spec15 = sweep.load(_spec_file(tmp_path, f'preset = "{name}"\nbandwidth_hz = 15'))
    assert spec15.bandwidth_hz == 15.0 and dict(spec15.pid_options) == _options(pid)
    assert spec15.digest() != spec.digest()


def test_sweep_summary_records_the_preset(tmp_path, preset):
    pytest.importorskip("pyarrow")
    from nanostage.studies import sweep

    name, _, pid = preset
    spec = sweep.load(_spec_file(tmp_path, f'preset = "{name}"'))
    out = tmp_path / "out"
    with ThreadPoolExecutor(1) as ex:
        sweep.run_sweep(spec, out, executor=ex)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["preset"] == name and summary["bandwidth_hz"] == pid["bandwidth_hz"]
    assert summary["pid_options"] == _options(pid)
    assert f"preset {name}" in (out / "report.html").read_text()


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (f'preset = "{PRESET}"\nstage = "stage.toml"', "stage and preset exclude each other"),
        (f'preset = "{PRESET}"\n[stage]\nmass = 10.0', "got stage = a [stage] table"),
        ('preset = "paper"', "preset must be one of default, paper-calibrated, got 'paper'"),
    ],
)
def test_sweep_spec_refuses_a_preset_beside_a_stage(tmp_path, capsys, extra, needle):
    pytest.importorskip("pyarrow")
    pytest.importorskip("distributed")
    pytest.importorskip("tqdm")
    Stage.default().to_toml(tmp_path / "stage.toml")
    path = _spec_file(tmp_path, extra)
    out = tmp_path / "out"
    capsys.readouterr()
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and str(path) in err, err
    assert not out.exists()
