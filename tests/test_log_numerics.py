"""No overflow, warning or stray exception for any log inside the physical ranges.

The corners of the ranges of ``nanostage.io.logs`` (period 1e-7 and 1 s, positions from 0
and 1e-300 m to 10 m, forces from 0 and 1e-300 N to 2.5e3 N, quantised or not) through
``estimate`` and ``identify`` with every warning an error: each log either gives finite
results or is refused by a ``ValueError`` (a log that does not move or push cannot be
identified). Found this way: a still log made the observer's covariance lose positivity
(``invalid value in log``), fixed in ``observer_tuning._prior``.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from nanostage.identify import estimate, identify
from nanostage.io import Log

pytestmark = pytest.mark.filterwarnings("error")


def corner_log(n, period, x_amp, f_amp, quantised):
    k = np.arange(n)
    phase = 2 * np.pi * 2 * k / n
    x = x_amp * np.sin(phase)
    if quantised:
        q = x_amp / 10 or 1.0
        x = np.round(x / q) * q
    v = np.cos(phase)
    noise = np.random.default_rng(1).standard_normal(n)
    force = f_amp * (0.5 * np.sign(v) + 0.2 * v - np.sin(phase) + 0.01 * noise)
    return Log(time=k * period, position=x, force=force)


CORNERS = list(
    itertools.product([1e-7, 1e-3, 1.0], [0.0, 1e-300, 1e-9, 10.0], [0.0, 1e-300, 2.0, 2.5e3])
)


@pytest.mark.parametrize(("period", "x_amp", "f_amp"), CORNERS)
def test_estimate_at_the_corners_of_the_ranges(period, x_amp, f_amp):
    for quantised in (False, True):
        est = estimate(corner_log(40, period, x_amp, f_amp, quantised), 2.0)
        assert np.all(np.isfinite(est.friction_smoothed))
        assert np.all(np.isfinite(est.velocity_smoothed_std))


@pytest.mark.parametrize(
    ("period", "x_amp", "f_amp"),
    list(itertools.product([1e-7, 1.0], [1e-300, 1e-9, 10.0], [1e-300, 2.5e3])),
)
def test_identify_at_the_corners_of_the_ranges(period, x_amp, f_amp):
    log = corner_log(80, period, x_amp, f_amp, False)
    try:
        ident = identify(log, models=("coulomb-viscous", "stribeck"))
    except ValueError:
        return  # refused for its content, in one message (the CLI names the log)
    assert all(np.isfinite(v) for v in ident.idim.values.values())
    ident.stage("stribeck")
    assert "NaN" not in ident.to_json()
