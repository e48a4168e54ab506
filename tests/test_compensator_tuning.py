"""``nanostage tune --compensator KIND`` and ``reproduce --compensators``: the search space
each kind declares (nanostage.compensators.space), the tuned file read back by
``simulate --observer-config`` (the tuned score reproduced), the loop-margin bounds of
studies/tune/bounds.py, the further compensators' rows in the paper study, and bad input
(exit 2, one line, nothing written). One trajectory and a budget of 3 keep each search
short; the search itself is scipy's Nelder-Mead (tests/test_tune.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from nanostage import Stage
from nanostage.cli import main
from nanostage.compensators import (
    CompensatorConfig,
    DisturbanceObserver,
    ExtendedStateObserver,
    SageHusaR,
    design_for,
    load_design,
    registered,
)
from nanostage.compensators.space import search_space, tunable_kinds

STAGE = Stage.default()


@pytest.mark.parametrize("kind", tunable_kinds())
def test_the_start_of_every_search_space_is_the_kinds_default_design(kind):
    # u = 0 decodes to the default design's values: the same kernel parameters as the
    # kind's for_stage (the DOB and ESO rebuilt by bandwidth matching, to its 1e-10 tolerance)
    space = search_space(kind, STAGE)
    values = space.decode(np.zeros(len(space.parameters)))
    assert tuple(values.values()) == pytest.approx(space.start, rel=1e-12)
    _, got, _ = space.build(values).pack(0.0)
    _, want, _ = registered()[kind].for_stage(STAGE).pack(0.0)
    if kind in ("dob", "eso"):
        np.testing.assert_allclose(got, want, rtol=1e-7, atol=0.0)
    else:
        np.testing.assert_array_equal(got, want)
    # the DOB's default order 3 is the lowest with a strictly proper Q P^-1 (dob.py)
    assert space.at_bounds(values) == (["order"] if kind == "dob" else [])


def test_decode_clips_to_the_bounds_and_rounds_integers():
    space = search_space("dob", STAGE)
    far = space.decode([10.0, 9.6])  # 10 decades up, order 3 + 9.6
    assert far["bandwidth_hz"] == pytest.approx(0.1 * STAGE.control_rate)  # the bound
    assert far["order"] == 8.0
    assert space.at_bounds(far) == ["bandwidth_hz", "order"]
    assert space.decode([0.0, 0.6])["order"] == 4.0
    husa = search_space("kalman-sage-husa", STAGE)
    assert husa.names[-1] == "forgetting"
    built = husa.build(husa.decode([0, 0, 0, 0, 1e-4]))
    assert isinstance(built.r_schedule, SageHusaR)
    assert built.r_schedule.forgetting == pytest.approx(0.9996)


def test_kinds_without_parameters_are_refused_naming_the_tunable_ones():
    with pytest.raises(ValueError, match="'feedforward' has no tunable parameters; tunable kinds"):
        search_space("feedforward", STAGE)
    assert "feedforward" not in tunable_kinds() and "dob" in tunable_kinds()


def test_compensator_toml_round_trip_and_refusals(tmp_path):
    # the file holds the search-space values; read back it designs the same DOB
    cfg = CompensatorConfig("dob", {"bandwidth_hz": 40.0, "order": 4})
    path = tmp_path / "compensator.toml"
    cfg.to_toml(path)
    back = load_design(path)
    assert back == cfg
    a = design_for("dob", STAGE, back)
    b = DisturbanceObserver.matched(STAGE, 40.0, order=4)
    np.testing.assert_array_equal(a.pack()[1], b.pack()[1])
    with pytest.raises(ValueError, match="designs a 'dob' compensator, not 'eso'"):
        design_for("eso", STAGE, back)
    with pytest.raises(ValueError, match="needs the keys bandwidth_hz"):
        CompensatorConfig("eso", {"omega": 3.0}).build(STAGE)
    with pytest.raises(ValueError, match="kind must be one of dob, eso"):
        CompensatorConfig("feedforward", {})


def _one_line_error(capsys) -> str:
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith("nanostage: error:"), err
    return err[0]


@pytest.mark.parametrize("kind", ["feedforward", "bogus"])
def test_tune_refuses_a_kind_it_cannot_tune(tmp_path, capsys, kind):
    out = tmp_path / "t"
    assert main(["tune", "--compensator", kind, "--budget", "2", "--out", str(out)]) == 2
    line = _one_line_error(capsys)
    assert "--compensator" in line and repr(kind) in line and "dob, eso" in line
    assert not out.exists() and not list(tmp_path.iterdir())


def test_reproduce_refuses_an_unknown_compensator(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["reproduce", "--compensators", "dob,pid", "--out", str(out)]) == 2
    line = _one_line_error(capsys)
    assert "--compensators" in line and "'dob,pid'" in line and "eso" in line
    assert not list(tmp_path.iterdir())


@pytest.fixture
def short_move(monkeypatch):
    """The paper's linear move shortened to 1 mm with 0.2 s rests (one run ~7 s simulated
    instead of 53 s); the search logic is the same."""
    from nanostage.studies.paper import data

    monkeypatch.setattr(data, "LINEAR_DISTANCE_M", 1e-3)
    monkeypatch.setattr(data, "LINEAR_DWELL_S", 0.2)
    return ["--trajectory", "linear", "--distance-nm", "1e6", "--dwell-s", "0.2"]


@pytest.mark.parametrize(
    ("kind", "name"), [("eso", "compensator.toml"), ("kalman-sage-husa", "observer.toml")]
)
def test_tune_writes_a_file_that_simulate_reads_back_to_the_tuned_score(
    tmp_path, short_move, kind, name
):
    # one family each: a linear observer (compensator.toml) and a Kalman kind
    # (observer.toml with its own R law)
    from nanostage import PID
    from nanostage.cli._reproduce import load_compensator
    from nanostage.studies.paper.runs import run_with
    from nanostage.studies.tune.kinds import kind_runs

    dest = tmp_path / "tuned"
    argv = ["tune", "--compensator", kind, "--trajectories", "linear", "--budget", "3"]
    assert main([*argv, "--out", str(dest)]) == 0
    record = json.loads((dest / "tune.json").read_text())
    assert record["compensator"] == kind and len(record["history"]) == 3
    assert {p.name for p in dest.iterdir()} == {name, "tune.json", "convergence.png", "run.json"}
    best = min((h for h in record["history"] if h["stable"]), key=lambda h: h["mean_nrmse_percent"])
    design = load_design(dest / name)
    if kind == "eso":
        assert design == CompensatorConfig(kind, best["parameters"])
    else:
        assert isinstance(design.r_schedule, SageHusaR)
        assert design.r_schedule.forgetting == best["parameters"]["forgetting"]
    # the file through simulate's own loader, the tuned run again: the tuned score exactly
    comp = load_compensator(kind, dest / name, STAGE)
    spec = kind_runs(["linear"], kind)[0]
    again = run_with(spec, STAGE, STAGE, PID.for_stage(STAGE, 80.0), comp, 0)
    assert again.nrmse_percent == pytest.approx(best["mean_nrmse_percent"], rel=1e-12)
    # `simulate` itself: the same move, its reference sampled its own way (at most
    # REFERENCE_SAMPLES points, the last control instant of the move): within 0.1 %
    sim = tmp_path / "sim"
    argv = ["simulate", "--compensator", kind, "--observer-config", str(dest / name)]
    assert main([*argv, *short_move, "--no-trace", "--out", str(sim)]) == 0
    simulated = json.loads((sim / "summary.json").read_text())["nrmse_percent"]
    assert simulated == pytest.approx(best["mean_nrmse_percent"], rel=1e-3)


def test_dob_tuning_stays_inside_the_loop_margin_bounds(short_move):
    # every candidate simulated passed nanostage.analysis on the nominal stage (peak |S|
    # <= 2, disk margin >= 0.5: Seiler, Packard & Gahinet 2020); re-analysed here
    from nanostage.studies.tune import bounds, tune

    result = tune(compensator="dob", trajectories=("linear",), budget=3, workers=1)
    assert result.file_name == "compensator.toml"
    assert [r["parameter"] for r in result.comparison()][:2] == ["bandwidth_hz", "order"]
    space = result.space
    for e in result.history:
        if not e.rejected:
            verdict = bounds.check_compensator(STAGE, 80.0, space.build(e.parameters))
            assert verdict.admissible and verdict.peak_sensitivity <= bounds.MAX_PEAK_SENSITIVITY
    assert result.best_evaluation.objective <= result.start_evaluation.objective


def test_a_dob_too_fast_for_the_loop_is_rejected_unsimulated():
    # at 300 Hz the order-3 DOB's loop breaks the bounds (analysis only; 200 Hz passes)
    from nanostage.studies.tune import bounds

    fast = DisturbanceObserver.matched(STAGE, 300.0, order=3)
    verdict = bounds.check_compensator(STAGE, 80.0, fast)
    slow = ExtendedStateObserver.for_stage(STAGE)
    assert bounds.check_compensator(STAGE, 80.0, slow).admissible
    assert not verdict.admissible and verdict.violation > 0 and verdict.reason


def test_further_compensators_add_runs_after_the_papers_unchanged():
    from nanostage.studies.paper.runs import extra_kinds, paper_runs

    PAPER = ("kalman", "kalman-adaptive")

    assert extra_kinds() == () and extra_kinds(["kalman", "dob", "dob"]) == ("dob",)
    assert extra_kinds("all") == tuple(k for k in registered() if k not in PAPER)
    runs = paper_runs(("dob", "eso"))
    assert runs[:27] == paper_runs()  # the paper's runs first, as they were
    extra = runs[27:]
    assert [r.controller for r in extra] == ["dob"] * 13 + ["eso"] * 13
    assert [r.kind for r in extra[:13]] == ["sine"] * 12 + ["linear"]


def test_reproduce_with_a_dob_beside_the_papers_controllers(tmp_path, short_move):
    # the paper study alone (the constant-R and loop studies do not change); CSV columns as
    # before (tests/test_reproduce.py), the DOB's rows labelled by its kind
    import csv

    import nanostage
    from nanostage.studies.paper import PaperStudy

    dest = tmp_path / "rep"
    done = nanostage.reproduce(studies=(PaperStudy(),), compensators=("dob",), out=dest)
    sine = list(csv.DictReader((dest / "sine_nrmse.csv").open()))
    assert list(sine[0]) == [
        "frequency_hz", "amplitude_nm", "controller", "nrmse_percent", "rms_error_nm",
        "peak_error_nm",
    ]  # fmt: skip
    assert [r["controller"] for r in sine[24:]] == ["dob"] * 12 and len(sine) == 36
    linear = list(csv.DictReader((dest / "linear.csv").open()))
    assert [r["controller"] for r in linear] == ["pid", "pid+kf", "pid+kf-adaptive", "dob"]
    head = done.summary["compensators"]["dob"]
    dob_sines = [r["nrmse_percent"] for r in done["paper"].sine_rows()[24:]]
    assert head["sine_geometric_mean_nrmse_percent"] == pytest.approx(
        float(np.exp(np.mean(np.log(dob_sines)))), rel=1e-9
    )
    assert head["linear_nrmse_percent"] == done["paper"].linear_rows()[3]["nrmse_percent"]
    # the verdicts are about the paper's controllers: the comparison rows name none else
    assert all("dob" not in json.dumps(r) for r in done.summary["comparison_with_paper"])
    assert (dest / "compensators.png").stat().st_size > 10_000
    assert "<code>dob</code>" in (dest / "report.html").read_text()


def test_reproduce_runs_a_further_kind_with_a_tuned_design(tmp_path, capsys, monkeypatch):
    """``--compensator-config dob=FILE``: read and checked by the command line
    (``load_designs``), the DOB's rows are the file's design (100 Hz, order 4;
    ``design_for`` on the nominal stage, run as ``run_with`` runs it), not the default
    matched one; a file for a kind not among ``--compensators``, or for the paper's own
    kinds, is refused naming the option (exit 2, nothing written). The paper study alone
    on one sine and a 1 mm move (monkeypatched) keeps the test short."""
    import csv

    import nanostage
    from nanostage import PID
    from nanostage.cli._reproduce import load_designs
    from nanostage.studies.paper import PaperStudy, data
    from nanostage.studies.paper.runs import RunSpec, run_with

    monkeypatch.setattr(data, "SINE_FREQUENCIES_HZ", (0.5,))
    monkeypatch.setattr(data, "SINE_AMPLITUDES_M", (2e-6,))
    monkeypatch.setattr(data, "LINEAR_DISTANCE_M", 1e-3)
    monkeypatch.setattr(data, "LINEAR_DWELL_S", 0.2)
    design = CompensatorConfig("dob", {"bandwidth_hz": 100.0, "order": 4.0})
    path = tmp_path / "compensator.toml"
    design.to_toml(path)
    base = ["reproduce", "--beside", "none", "--workers", "1", "--compensators", "dob"]
    bad = tmp_path / "bad"
    for extra, needle in (
        (["--compensator-config", f"eso={path}"], "eso is not among --compensators"),
        (["--compensator-config", f"kalman={path}"], "kalman-adaptive take --observer-config"),
    ):
        assert main([*base, *extra, "--out", str(bad)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0] and "--compensator-config" in err[0]
        assert not bad.exists()
    designs = load_designs([("dob", path)], ("dob",), STAGE)
    assert designs == {"dob": design}
    dest = tmp_path / "rep"
    done = nanostage.reproduce(
        studies=(PaperStudy(),), compensators=("dob",), designs=designs, workers=1, out=dest
    )
    rows = [r for r in csv.DictReader((dest / "sine_nrmse.csv").open()) if r["controller"] == "dob"]
    assert len(rows) == 1
    (kept,) = [r for r in done["paper"].sine_rows() if r["controller"] == "dob"]
    spec = RunSpec("sine", "dob", 0.5, 2e-6)
    pid = PID.for_stage(STAGE, 80.0)
    tuned = run_with(spec, STAGE, STAGE, pid, design_for("dob", STAGE, design), 0)
    default = run_with(spec, STAGE, STAGE, pid, DisturbanceObserver.for_stage(STAGE), 0)
    assert kept["nrmse_percent"] == tuned.nrmse_percent
    assert float(rows[0]["nrmse_percent"]) == pytest.approx(tuned.nrmse_percent, rel=1e-5)
    assert abs(tuned.nrmse_percent - default.nrmse_percent) > 1e-3 * default.nrmse_percent
    summary = json.loads((dest / "summary.json").read_text())
    assert summary["compensators"]["dob"]["design"] == design.to_dict()
