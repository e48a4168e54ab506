"""Observer tuning: scipy's Nelder-Mead in log coordinates, from the paper's Q and R."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nanostage.compensators import ConstantR, ObserverConfig, VelocityScaledR
from nanostage.studies.tune.search import UNSTABLE_PENALTY, _decode, tune, tuning_runs


@pytest.fixture(scope="module")
def result():
    return tune(trajectories=("sine-grid",), budget=4, workers=1)


def test_budget_is_respected_and_the_start_is_evaluated_first(result):
    assert len(result.history) == 4
    start = result.history[0]
    assert start.config == ObserverConfig.paper()
    # the objective is the mean log10 NRMSE over the 12 sines (module docstring)
    assert start.mean_nrmse_percent == pytest.approx(10**start.objective)


def test_best_is_the_minimum_over_stable_candidates(result):
    best = result.best_evaluation
    assert best.stable
    assert best.objective == min(e.objective for e in result.history if e.stable)
    assert result.best == best.config
    assert best.objective <= result.start_evaluation.objective


def test_r_is_held_because_only_q_over_r_sets_the_gain(result):
    assert all(e.config.R == ObserverConfig.paper().R for e in result.history)
    # the gain is invariant to a common scaling of Q and R (why R is not searched)
    from nanostage import Stage

    s = Stage.default()
    a = ObserverConfig.paper().build(s.mass, s.force_constant, s.control_period)
    cfg = ObserverConfig.paper()
    b = ObserverConfig(tuple(10 * q for q in cfg.Q), 10 * cfg.R).build(
        s.mass, s.force_constant, s.control_period
    )
    np.testing.assert_allclose(a.steady_state_gain(), b.steady_state_gain(), rtol=1e-8)


def test_comparison_lists_every_searched_parameter(result):
    names = [row["parameter"] for row in result.comparison()]
    assert names[:5] == ["Q_x", "Q_v", "Q_F", "Q_dF", "R"]
    assert "observer bandwidth" in names


def test_decode_maps_log_coordinates_within_bounds():
    start = ObserverConfig.paper(adaptive=True)
    cfg = _decode(np.array([1.0, -1.0, 0.0, 20.0, math.log10(3e-5), 9.0]), start, True)
    assert cfg.Q[0] == pytest.approx(start.Q[0] * 10)
    assert cfg.Q[1] == pytest.approx(start.Q[1] / 10)
    assert cfg.Q[3] == pytest.approx(start.Q[3] * 1e6)  # clipped to the 6-decade box
    assert isinstance(cfg.r_schedule, VelocityScaledR)
    assert cfg.r_schedule.reference_velocity == pytest.approx(3e-5)
    assert cfg.r_schedule.exponent == 4.0  # clipped
    assert isinstance(_decode(np.zeros(4), ObserverConfig.paper(), False).r_schedule, ConstantR)


def test_runs_per_set():
    assert len(tuning_runs(["sine-grid"])) == 12
    linear = tuning_runs(["linear"])
    assert len(linear) == 1 and linear[0].controller == "pid+kf-adaptive"


def test_unstable_candidate_scores_the_penalty():
    from nanostage import Stage
    from nanostage.studies.tune.search import _score

    stage = Stage.default().replace(current_limit=0.01)  # cannot beat the friction
    spec = tuning_runs(["sine-grid"])[-1]
    value, ok = _score((spec, stage, stage, 80.0, ObserverConfig.paper(), 0))
    assert not ok and value == UNSTABLE_PENALTY


def test_bad_arguments_name_the_argument():
    with pytest.raises(ValueError, match="trajectories must be"):
        tune(trajectories=("circle",), budget=1)
    with pytest.raises(ValueError, match="budget"):
        tune(trajectories=("sine-grid",), budget=0)


def test_parameters_on_the_edge_of_the_search_box_are_reported():
    from nanostage.studies.tune.search import Q_DECADES, _at_bounds

    start = ObserverConfig.paper(adaptive=True)
    edge = _decode(np.array([Q_DECADES, 0.0, -Q_DECADES, 1.0, -2.0, 0.5]), start, True)
    assert _at_bounds(edge, start) == ["Q_x", "Q_F", "reference_velocity", "exponent"]
    assert _at_bounds(start, start) == []


def test_search_on_a_stage_with_a_mode_stays_inside_the_analysis_bounds(monkeypatch):
    """tune bounded by the loop analysis (studies/tune/bounds.py): on a stage with a 250 Hz
    mode the PID is kept at 22 Hz, and the paper's observer beside it has peak |S| 2.3
    (nanostage.analysis); the start is moved inside the bounds, a rejected candidate is
    never simulated, and the search ends on an admissible candidate inside its box. One
    sine per candidate keeps the run short (the search logic is the same for 12)."""
    from nanostage import PID, Stage
    from nanostage.mode import FlexibleMode
    from nanostage.studies.tune import bounds, search

    stage = Stage.default().replace(mode=FlexibleMode(250.0, damping=0.02, mass_ratio=0.2))
    bandwidth = 0.99 * PID.max_bandwidth_hz(stage)
    assert not bounds.check_candidate(stage, bandwidth, ObserverConfig.paper()).admissible
    monkeypatch.setattr(search, "tuning_runs", lambda sets: tuning_runs(sets)[:1])
    calls = []
    real = search.run_one

    def counting(*args, **kwargs):
        calls.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(search, "run_one", counting)
    result = tune(stage, trajectories=("sine-grid",), budget=5, workers=1, bandwidth_hz=bandwidth)
    admitted = [e for e in result.history if not e.rejected]
    assert len(calls) == len(admitted)  # one run each; the rejected ones ran nothing
    assert result.extra["start_q_f_lowered_decades"] >= 1
    assert not result.history[0].rejected
    assert all(e.objective > search.UNSTABLE_PENALTY for e in result.history if e.rejected)
    verdict = bounds.check_candidate(stage, bandwidth, result.best)
    assert verdict.admissible
    assert verdict.peak_sensitivity <= bounds.MAX_PEAK_SENSITIVITY
    assert result.extra["at_search_bound"] == []
