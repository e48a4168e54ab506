"""Calibration on the founding paper's PID-only facts, and the presets it writes (issue 14).

The facts are those of the paper's Figs. 4, 6 and 8 (PID alone); the objective and the
phase measurement are checked against closed forms, the preset against the file and the
paper's headline figure it was fitted to.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from nanostage import PID, Stage, presets
from nanostage.cli import main
from nanostage.studies.calibration import PARAMETERS, PidDesign
from nanostage.studies.calibration.facts import PAPER_PID_NRMSE, phase_lag_deg, run_fact_job
from nanostage.studies.calibration.search import (
    _bounds,
    _decode,
    build,
    objective_terms,
    reachable_bandwidth_hz,
)
from nanostage.studies.paper.runs import peak_to_motion_edge

PAPER_GRID = {
    # the paper's facts exactly: 8.42 % at the headline, flat in f, falling with a
    (f, a): PAPER_PID_NRMSE * (2000.0 / a) ** 0.5
    for f in (0.5, 1.0, 1.5)
    for a in (1000.0, 2000.0, 10000.0)
}


def test_phase_lag_of_a_delayed_sine_is_two_pi_f_tau():
    # x(t) = sin(2 pi f (t - tau)) lags by 360 f tau degrees (exact over whole periods)
    f, tau = 0.5, 0.02
    t = np.arange(0, 4.0, 1e-3)
    lag = phase_lag_deg(t, np.sin(2 * np.pi * f * t), np.sin(2 * np.pi * f * (t - tau)), f)
    assert lag == pytest.approx(360 * f * tau, rel=1e-9)
    lead = phase_lag_deg(t, np.sin(2 * np.pi * f * t), np.sin(2 * np.pi * f * (t + tau)), f)
    assert lead == pytest.approx(-360 * f * tau, rel=1e-9)


def test_the_objective_is_zero_on_the_paper_facts_and_a_squared_log_off_them():
    terms = objective_terms(PAPER_GRID, 4.8, 2000.0, 0.2)
    assert terms["total"] == pytest.approx(0.0, abs=1e-24)
    twice = dict(PAPER_GRID)
    twice[(0.5, 2000.0)] *= 2
    t2 = objective_terms(twice, 4.8, 1000.0, 0.2)
    assert t2["nrmse"] == pytest.approx(math.log(2) ** 2)
    assert t2["linear_peak"] == pytest.approx(math.log(2) ** 2)
    # 2x at 2000 nm over the frequencies: ln(2)^2 at one of three amplitudes
    assert t2["flat_frequency"] == pytest.approx(math.log(2) ** 2 / 3)
    # at 0.5 Hz the NRMSE now rises from 1000 to 2000 nm: the step's squared log
    assert t2["falls_amplitude"] == pytest.approx(math.log(2 / 2**0.5) ** 2)
    # no lag and a peak 1 s from a reversal (window 0.5 s): one each
    t3 = objective_terms(PAPER_GRID, 0.0, 2000.0, 1.0)
    assert t3["phase_lag"] == pytest.approx(1.0) and t3["at_reversal"] == pytest.approx(1.0)
    assert objective_terms({**PAPER_GRID, (0.5, 2000.0): math.inf}, 4.8, 2e3, 0.1)["total"] == 1e6


def test_every_point_of_the_search_box_is_a_pid_the_design_rule_accepts():
    # PID.for_stage's mode rule (docs/analysis.md, gain stabilisation): on the candidate
    # stage the loop gain |C(jw) k_A X2/F(jw)| stays <= 1/2 over w_m (1 +- 4 zeta), and
    # the search holds the nonlinear PID's large-error gain (1 + alpha) |L| to it too;
    # the loop gain is recomputed here with python-control from the PID's gains and
    # FlexibleMode.transfer_function, not with the rule's own code
    import control as ct
    from scipy.stats import qmc

    box = np.array(_bounds())
    points = qmc.scale(qmc.Sobol(len(box), seed=1).random(8), box[:, 0], box[:, 1])
    for x in points:
        values = _decode(x)
        stage, design = build(values)
        limit = PID.max_bandwidth_hz(stage, design.phase_margin_deg, design.integral_ratio)
        reachable = reachable_bandwidth_hz(stage, design.integral_ratio, design.nonlinear_gain)
        assert reachable <= limit
        assert design.bandwidth_hz == pytest.approx(values["bandwidth_fraction"] * reachable)
        pid = design.build(stage)  # never refused
        s = ct.tf("s")
        wf = 2 * np.pi * pid.derivative_cutoff_hz
        c = pid.kp + pid.ki / s + pid.kd * s / (1 + s / wf)
        loop = c * stage.force_constant * ct.tf(*stage.force_to_position())
        mode = stage.mode
        band = 2 * np.pi * mode.frequency * (1 + 4 * mode.damping * np.linspace(-1, 1, 161))
        large_error = (1 + design.nonlinear_gain) * np.max(np.abs(loop(1j * band)))
        assert large_error <= 0.5 * (1 + 1e-9)
    # a linear PID reaches the rule's limit and no further: 0.1 % above it is refused
    assert reachable_bandwidth_hz(stage, design.integral_ratio, 0.0) == limit
    with pytest.raises(ValueError, match="structural mode"):
        PID.for_stage(stage, limit * 1.001, **design.options())


def test_peak_to_motion_edge_on_a_synthetic_move():
    from nanostage.sim import SimulationResult

    t = np.arange(0, 3.0, 1e-3)
    ref = np.clip(t - 1.0, 0.0, 1.0) * 4e-4  # starts at 1 s, stops at 2 s
    err = np.exp(-(((t - 2.3) / 0.01) ** 2)) * 1e-6  # peak at 2.3 s
    z = np.zeros_like(t)
    # velocity, current, friction, its estimate, innovation, nis: unused here
    r = SimulationResult(t, ref, ref - err, ref - err, err, z, z, z, z, z, z, True)
    assert peak_to_motion_edge(r) == pytest.approx(0.3, abs=2e-3)


def test_presets_default_is_the_default_stage_and_an_unknown_name_is_refused():
    stage, pid = presets.load("default")
    assert stage == Stage.default() and pid == presets.DEFAULT_PID
    assert PID.for_stage(stage, **pid) == PID.for_stage(Stage.default(), 80.0)
    with pytest.raises(ValueError, match=r"preset must be one of default, .*paper-calibrated"):
        presets.load("nope")


def test_the_calibrated_preset_is_the_file_within_the_search_bounds():
    text = (presets.resources.files(presets) / "paper-calibrated.toml").read_text()
    assert text.startswith("# produced by: python examples/10_calibrate_paper.py")
    stage, pid = presets.load("paper-calibrated")
    # the stage is the search's build of its recorded values
    values = presets.record("paper-calibrated")["values"]
    assert sorted(values) == sorted(name for name, *_ in PARAMETERS)
    for name, low, high, _ in PARAMETERS:
        assert low <= values[name] <= high, name
    rebuilt, design = build(values)
    assert rebuilt == stage
    assert design.build(stage) == PID.for_stage(stage, **pid)


def test_the_calibrated_preset_fits_the_paper_headline_pid_figure():
    # Fig. 4: 8.42 % with a significant phase lag; the fit's claim, measured again. The
    # search's headline run is this one (same sine, seed 0), so its recorded term
    # ln(NRMSE / 8.42 %)^2 must come back exactly; under the mode rule the constrained
    # fit lands 1.44x above the paper's figure (docs/calibration.md), not on it
    stage, pid = presets.load("paper-calibrated")
    design = PidDesign(**pid)
    r = run_fact_job(("sine", stage, design, 0.5, 2e-6, 0))
    recorded = presets.record("paper-calibrated")["terms"]["nrmse"]
    assert math.log(r["nrmse_percent"] / PAPER_PID_NRMSE) ** 2 == pytest.approx(recorded, rel=1e-9)
    assert PAPER_PID_NRMSE / 2 < r["nrmse_percent"] < PAPER_PID_NRMSE * 2
    assert r["phase_lag_deg"] > 2.4


def test_simulate_takes_the_preset_and_refuses_it_beside_a_stage(tmp_path):
    dest = tmp_path / "sim"
    args = ["simulate", "--preset", "paper-calibrated", "--duration-s", "0.2"]
    assert main([*args, "--no-trace", "--out", str(dest)]) == 0
    summary = json.loads((dest / "summary.json").read_text())
    stage, pid = presets.load("paper-calibrated")
    assert summary["preset"] == "paper-calibrated"
    assert summary["bandwidth_hz"] == pid["bandwidth_hz"]
    assert summary["controller"]["kp"] == PID.for_stage(stage, **pid).kp
    assert summary["stage"] == json.loads(json.dumps(stage.to_dict()))
    toml = tmp_path / "stage.toml"
    Stage.default().to_toml(toml)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "nanostage.cli",
            *args,
            "--stage",
            str(toml),
            "--out",
            str(tmp_path / "never"),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "--stage and --preset" in proc.stderr and not (tmp_path / "never").exists()
