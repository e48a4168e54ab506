"""Metrics: the founding paper's NRMSE (eq. 8), RMS and peak error on closed-form cases."""

from __future__ import annotations

import numpy as np
import pytest

from nanostage.metrics import nrmse, peak, rms, tracking_errors


def _sine(n: int = 4000, amplitude: float = 2000.0) -> np.ndarray:
    # whole periods, so mean(sin^2) = 1/2 exactly
    t = np.arange(n) / n
    return amplitude * np.sin(2 * np.pi * 3 * t)


def test_nrmse_of_a_scaled_sine_is_the_scale_error():
    # eq. (8): x = (1 - e) x_ref  ->  sqrt(e^2 mean(x_ref^2) / var(x_ref)) = e (zero-mean ref)
    ref = _sine()
    assert nrmse(ref, 0.95 * ref) == pytest.approx(5.0, rel=1e-12)


def test_nrmse_of_a_constant_offset():
    # offset c on a sine of amplitude A: sqrt(c^2 / (A^2 / 2)) * 100
    ref = _sine(amplitude=2000.0)
    assert nrmse(ref, ref + 10.0) == pytest.approx(10.0 / np.sqrt(2000.0**2 / 2) * 100, rel=1e-12)


def test_nrmse_uses_the_variance_not_the_mean_square():
    # a reference with a large mean: the denominator is var(x_ref), not mean(x_ref^2)
    ref = 1e6 + _sine(amplitude=1.0)
    assert nrmse(ref, ref + 0.1) == pytest.approx(0.1 / np.sqrt(0.5) * 100, rel=1e-9)


def test_nrmse_is_zero_for_perfect_tracking_and_100_for_holding_the_mean():
    ref = _sine()
    assert nrmse(ref, ref) == 0.0
    assert nrmse(ref, np.full_like(ref, ref.mean())) == pytest.approx(100.0, rel=1e-12)


def test_rms_and_peak_closed_forms():
    ref = _sine(amplitude=1.0)
    # error = 0.2 sin: rms = 0.2 / sqrt(2), peak = 0.2
    assert rms(ref, 0.8 * ref) == pytest.approx(0.2 / np.sqrt(2), rel=1e-12)
    assert peak(ref, 0.8 * ref) == pytest.approx(0.2, rel=1e-6)
    assert rms([1.0, 1.0, 1.0], [0.0, 2.0, 1.0]) == pytest.approx(np.sqrt(2 / 3))
    assert peak([1.0, 1.0, 1.0], [0.0, 4.0, 1.0]) == 3.0


@pytest.mark.parametrize("func", [nrmse, rms, peak])
def test_bad_input_names_the_argument(func):
    with pytest.raises(ValueError, match="measured must have the length"):
        func([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="reference must hold only finite"):
        func([1.0, np.nan], [1.0, 2.0])
    with pytest.raises(ValueError, match="measured must be a 1-D array"):
        func([1.0, 2.0], [[1.0, 2.0]])
    with pytest.raises(ValueError, match="reference must hold at least 1"):
        func([], [])


def test_nrmse_refuses_a_constant_reference():
    with pytest.raises(ValueError, match="reference must not be constant"):
        nrmse([1.0, 1.0], [1.0, 2.0])


def test_tracking_errors_equal_the_three_functions_to_the_bit():
    # one error signal for the three figures: each must be its own function's, bit for bit
    # (the sweep's rows are compared with simulate's nrmse() by ==)
    rng = np.random.default_rng(3)
    for n in (2, 7, 4000, 12_501):
        ref = _sine(n) + rng.normal(0.0, 1.0, n)
        meas = ref + rng.normal(0.0, 3.0, n)
        got = tracking_errors(ref, meas)
        assert got == (nrmse(ref, meas), rms(ref, meas), peak(ref, meas))
    with pytest.raises(ValueError, match="reference must not be constant"):
        tracking_errors([1.0, 1.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="measured must have the length"):
        tracking_errors([1.0, 2.0], [1.0])
