"""The closed loop's observer step (``compensators._kernels.kalman.kalman_step``, written
out on scalars) against the plain filter step ``kf_step`` (loops over the 4x4 arrays),
bit for bit.

``kf_step`` is the obvious form of the filter: ``x = F x + B u``, ``P = F P F' + Q``,
``K = P H' / (H P H' + R_k)``, the Joseph update ``P = (I - K H) P (I - K H)' + K R_k K'``
(``tests/test_observer.py`` checks it against filterpy's ``KalmanFilter`` and a plain
numpy twin). The loop's step claims the same operations in the same order, so the same
IEEE 754 doubles, for every R law (the R law's state included); these tests hold it to
that, step by step, through the dispatch the loop calls (``compensators._kernels.step``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from nanostage import Stage
from nanostage.compensators import (
    ConstantR,
    CovarianceMatchingR,
    KalmanFrictionObserver,
    ReferenceScaledR,
    SageHusaR,
    VelocityScaledR,
)
from nanostage.compensators import _kernels as ck
from nanostage.compensators._kernels import kalman as kk

STEPS = 400


def dense_covariance(scale: np.ndarray, seed: int) -> np.ndarray:
    """A covariance with every entry non-zero: ``D C D``, ``C`` a random correlation
    matrix (positive definite: ``G G' / n + I`` normalised), ``D = diag(scale)``."""
    g = np.random.default_rng(seed).standard_normal((4, 4))
    c = g @ g.T / 4 + np.eye(4)
    c /= np.sqrt(np.outer(np.diag(c), np.diag(c)))
    return c * np.outer(scale, scale)


LAWS = {
    "constant": ConstantR(),
    "velocity-scaled": VelocityScaledR(reference_velocity=1e-3, exponent=1.7, max_factor=50.0),
    "reference-scaled": ReferenceScaledR(reference_velocity=1e-3, exponent=2.0),
    # a short window: it fills, slides and is re-summed (once per window) within the run
    "covariance-matching": CovarianceMatchingR(window=50),
    "sage-husa": SageHusaR(forgetting=0.99),
}


def observer(tuning: str, law: str) -> KalmanFrictionObserver:
    """The paper's observer on the default stage with R law ``law``, or (``"dense"``) one
    whose ``Q`` and ``P0`` have every entry non-zero and whose ``R`` is of the order of
    the predicted position variance, so that every term of every sum counts."""
    if tuning == "paper":
        return dataclasses.replace(
            KalmanFrictionObserver.paper(Stage.default()), r_schedule=LAWS[law]
        )
    return KalmanFrictionObserver(
        10.0,
        10.0,
        1.6e-4,
        Q=dense_covariance(np.array([1e-10, 1e-7, 1e-2, 1.0]), 1),
        R=1e-18,
        x0=[1e-6, -1e-5, 0.05, 0.3],
        P0=dense_covariance(np.array([1e-8, 1e-5, 0.1, 10.0]), 2),
        r_schedule=LAWS[law],
    )


def samples(period: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 20 um, 5 Hz sine's positions with 2 nm of noise, a current in step with its
    acceleration, and the reference velocity (the reference-scaled law's input)."""
    t = np.arange(STEPS) * period
    w = 2 * np.pi * 5.0
    rng = np.random.default_rng(13)
    position = 2e-5 * np.sin(w * t) + 2e-9 * rng.standard_normal(STEPS)
    current = -0.3 * np.sin(w * t) + 0.01 * rng.standard_normal(STEPS)
    return current, position, 2e-5 * w * np.cos(w * t)


@pytest.mark.kernel
@pytest.mark.parametrize("law", list(LAWS))
@pytest.mark.parametrize("tuning", ["paper", "dense"])
def test_loop_step_equals_kf_step_bit_for_bit(tuning, law):
    obs = observer(tuning, law)
    current, position, v_ref = samples(obs.period)
    code, p, s = obs.pack(0.0)
    assert code == ck.KALMAN
    rs0 = obs.r_schedule.initial_state()
    # the state layout: x (4), P (16), then the R law's state
    assert s.size == kk.S_R + rs0.size == 4 + 16 + rs0.size
    Fs, Bs, Qs, r, d = obs.packed()
    x, P, rs = obs.x0 / d, obs.P0 / np.outer(d, d), rs0.copy()
    tmp = np.empty((4, 4))
    out = np.zeros(ck.N_OUT)
    u_prev = 0.0
    for k in range(STEPS):
        u_ff = ck.step(code, p, s, u_prev, position[k], v_ref[k], 0.0, out)
        nu = kk.kf_step(Fs, Bs, Qs, r, rs, d, x, P, u_prev, position[k] / d[0], tmp, v_ref[k])
        where = f"{tuning} tuning, {law} R, step {k}"
        np.testing.assert_array_equal(s[kk.S_X : kk.S_X + 4], x, err_msg=where)
        np.testing.assert_array_equal(s[kk.S_P : kk.S_R], P.ravel(), err_msg=where)
        np.testing.assert_array_equal(s[kk.S_R :], rs, err_msg=where)
        assert out[ck.OUT_INNOV] == nu * d[0], where
        assert out[ck.OUT_FHAT] == x[kk.FR] * d[kk.FR], where
        assert u_ff == out[ck.OUT_FHAT] / obs.force_constant, where
        # NIS nu^2 / S: S > 0 (a variance plus R_k > 0)
        assert math.isfinite(out[ck.OUT_NIS]) and out[ck.OUT_NIS] >= 0.0, where
        u_prev = current[k]
    # the covariance stayed exactly symmetric (mirrored, not recomputed)
    Pk = s[kk.S_P : kk.S_R].reshape(4, 4)
    np.testing.assert_array_equal(Pk, Pk.T)
    if law == "covariance-matching":
        assert s[kk.S_R + kk.RS_COUNT] == 50  # the window filled and slid


@pytest.mark.kernel
def test_ieee_div_is_the_quotient():
    # IEEE 754 division is correctly rounded: the same double as Python's ``/`` (the
    # helper only leaves out numba's zero-division check)
    rng = np.random.default_rng(3)
    a = rng.standard_normal(200) * 10.0 ** rng.integers(-30, 30, 200)
    b = rng.standard_normal(200) * 10.0 ** rng.integers(-30, 30, 200)
    got = np.array([kk.ieee_div(float(x), float(y)) for x, y in zip(a, b, strict=True)])
    np.testing.assert_array_equal(got.view(np.uint64), (a / b).view(np.uint64))
