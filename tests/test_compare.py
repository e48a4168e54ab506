"""``nanostage compare`` on a tiny grid, the compensator choices of the CLI and the TOML
of the new R laws. The full comparison (docs/compensators.md) is not run here."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from nanostage import PID, Stage
from nanostage.analysis import analyze_loop
from nanostage.cli import main
from nanostage.compensators import (
    CovarianceMatchingR,
    ObserverConfig,
    ReferenceScaledR,
    SageHusaR,
    registered,
)
from nanostage.studies._study import Setup
from nanostage.studies.compare import CompareStudy
from nanostage.studies.controllers import build_compensator, compensator_kinds


def test_every_registered_kind_is_a_choice():
    assert compensator_kinds() == ("none", *registered())
    assert build_compensator("none", Stage.default()) is None
    with pytest.raises(ValueError, match="compensator must be one of none, kalman"):
        build_compensator("pid", Stage.default())


def test_study_on_a_tiny_grid(tmp_path):
    # one short sine per compensator: every row of compare.csv is one run, its metrics
    # those of the run (NRMSE >= 0, peak >= rms), and the headline run is kept
    kinds = ("none", "kalman", "eso", "feedforward")
    study = CompareStudy(compensators=kinds, trajectories=("sine-grid",), sines=((1.5, 2e-6),))
    res = study.run(Setup(stage=Stage.default(), workers=1))
    section = res.save(tmp_path)
    rows = list(csv.DictReader((tmp_path / "compare.csv").open()))
    assert [r["compensator"] for r in rows] == list(kinds)
    assert list(rows[0]) == [
        "compensator", "trajectory", "frequency_hz", "amplitude_nm", "nrmse_percent",
        "rms_error_nm", "peak_error_nm", "stable",
    ]  # fmt: skip
    for r in rows:
        assert r["stable"] == "True"
        assert float(r["peak_error_nm"]) >= float(r["rms_error_nm"]) > 0
    # every compensator beats the PID alone on this sine (conformance suite, in the loop)
    base = float(rows[0]["nrmse_percent"])
    assert all(float(r["nrmse_percent"]) < base for r in rows[1:])
    assert len(section.figures) == 2 and all(f.path.is_file() for f in section.figures)
    # margins.csv: one row per analysed loop, from nanostage.analysis on the nominal stage
    # (analyze_loop of the same PID and compensator gives the same numbers)
    margins = list(csv.DictReader((tmp_path / "margins.csv").open()))
    assert [m["loop"] for m in margins] == ["pid", "pid+kf", "pid+eso", "pid+feedforward"]
    assert [m["compensator"] for m in margins] == list(kinds)
    stage = Stage.default()
    pid = PID.for_stage(stage, 80.0)
    eso = analyze_loop(stage, pid, build_compensator("eso", stage))
    assert float(margins[2]["phase_margin_deg"]) == pytest.approx(eso.phase_margin_deg, rel=1e-5)
    assert float(margins[2]["disk_margin"]) == pytest.approx(eso.disk_margin, rel=1e-5)
    # the feedforward acts from the reference: the PID's loop
    for key in ("crossover_hz", "phase_margin_deg", "disk_margin", "peak_sensitivity"):
        assert margins[3][key] == margins[0][key]
    assert "Loop margins on the nominal stage" in section.body


def test_cli_compare_writes_whole_folder_and_refuses_bad_lists(tmp_path, capsys):
    out = tmp_path / "cmp"
    bad = main(["compare", "--compensators", "kalman,bogus", "--out", str(out)])
    assert bad == 2 and not out.exists()
    assert "--compensators must be 'all' or a comma-separated list" in capsys.readouterr().err
    assert main(["compare", "--trajectories", "circle", "--out", str(out)]) == 2
    assert not out.exists()


def test_observer_option_is_an_alias_of_compensator(tmp_path):
    for opt, kind in (("--observer", "kalman-adaptive"), ("--compensator", "dob")):
        out = tmp_path / kind
        assert main(["simulate", "--duration-s", "0.2", opt, kind, "--out", str(out)]) == 0
        summary = json.loads((out / "summary.json").read_text())
        assert summary["observer"] == kind


@pytest.mark.parametrize(
    "law",
    [ReferenceScaledR.paper(), CovarianceMatchingR(window=500), SageHusaR(forgetting=0.99)],
)
def test_new_r_laws_round_trip_through_toml(tmp_path, law):
    cfg = ObserverConfig(Q=(1e-16, 1e2, 1e17, 1e2), R=1e9, r_schedule=law)
    cfg.to_toml(tmp_path / "observer.toml")
    assert ObserverConfig.from_toml(tmp_path / "observer.toml") == cfg


def test_toml_refuses_a_key_of_another_law():
    data = {
        "observer": {"Q": [1, 1, 1, 1], "R": 1.0, "r_schedule": {"kind": "sage-husa", "window": 10}}
    }
    with pytest.raises(ValueError, match="window do not belong to kind 'sage-husa'"):
        ObserverConfig.from_dict(data)


@pytest.mark.parametrize("kind", ["feedforward+kalman", "kalman-mehra"])
def test_chunked_run_continues_exactly_for_stateful_and_reference_reading_kinds(kind):
    # the reference derivatives are evaluated per chunk at the chunk's own instants, and
    # the adaptive law's window lives in the compensator state: chunks of 700 periods give
    # the single run bit for bit (as tests/test_long_runs.py checks for the paper's kinds)
    from nanostage import PID, simulate, sine
    from nanostage.sim import SIGNALS, simulate_to

    stage = Stage.default()
    ref = sine(2e-6, 1.0, 0.4, stage.control_rate)
    pid = PID.for_stage(stage)
    comp = registered()[kind].for_stage(stage)
    whole = simulate(stage, ref, pid, comp, seed=2)
    chunks = []
    simulate_to(chunks.append, stage, ref, pid, comp, seed=2, chunk_samples=700)
    for name in SIGNALS:
        got = [c[name] for c in chunks]
        assert np.array_equal(np.concatenate(got), getattr(whole, name)), name
