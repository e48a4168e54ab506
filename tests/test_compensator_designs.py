"""The compensators beyond the paper, each verified on its own: the innovation-based R
laws against the truth of synthetic data, the DOB's discrete transfer functions and the
observer bandwidth against python-control, the ESO's poles against its design, the
feedforward against the friction models' own offline response."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from numba import njit

from nanostage import Stage
from nanostage.compensators import (
    CovarianceMatchingR,
    DisturbanceObserver,
    ExtendedStateObserver,
    FeedforwardKalman,
    KalmanFrictionObserver,
    ModelFeedforward,
    SageHusaR,
)
from nanostage.compensators import _kernels as ck
from nanostage.compensators._kernels import kalman as kk
from nanostage.compensators.bandwidth import disturbance_response
from nanostage.friction import LuGre, response

STAGE = Stage.default()
T = STAGE.control_period
M = STAGE.mass
KA = STAGE.force_constant
# a consistent model for the R laws: friction and its rate as random walks (per step, SI)
Q_TRUE = np.array([0.0, 0.0, 1e-8, 1e-4])
R_TRUE = (1e-9) ** 2


@njit(cache=True)
def _model_data(F, q_sd, r_sd, w, v, y):
    """y_k = x_k[0] + v_k, x_k = F x_{k-1} + w_k (u = 0): the filter's own model."""
    x = np.zeros(4)
    for k in range(y.size):
        x = F @ x
        for i in range(4):
            x[i] += q_sd[i] * w[k, i]
        y[k] = x[0] + r_sd * v[k]


def _observer(R, schedule=None):
    return KalmanFrictionObserver(
        M, KA, T, Q=Q_TRUE, R=R, P0=np.diag([1e-16, 1e-8, 1.0, 1.0]), r_schedule=schedule
    )


def run_open(code, p, s, u, y, v_ref, a_ref, u_ff, out):
    """The compiled step over logged sequences, open loop: step k sees u[k] (the command
    of the previous period), y[k], v_ref[k], a_ref[k]."""
    row = np.zeros(ck.N_OUT)
    step = ck.step
    for k in range(y.size):
        u_ff[k] = step(code, p, s, u[k], y[k], v_ref[k], a_ref[k], row)
        out[k] = row


def _run(obs, y):
    code, p, s = obs.pack(0.0)
    n = y.size
    out = np.zeros((n, ck.N_OUT))
    zeros = np.zeros(n)
    run_open(code, p, s, zeros, y, zeros, zeros, np.zeros(n), out)
    return s, out


def _data(seed, n):
    rng = np.random.default_rng(seed)
    y = np.empty(n)
    obs = _observer(R_TRUE)
    _model_data(
        obs.F,
        np.sqrt(Q_TRUE),
        math.sqrt(R_TRUE),
        rng.standard_normal((n, 4)),
        rng.standard_normal(n),
        y,
    )
    return y


SEEDS = range(50)
N_STEPS = 10_000


@pytest.fixture(scope="module")
def runs():
    return [_data(seed, N_STEPS) for seed in SEEDS]


def test_nis_mean_is_one_at_the_true_r(runs):
    # a consistent filter: NIS ~ chi^2(1), E = 1 (Bar-Shalom, Li, Kirubarajan 2001, 5.4)
    means = []
    for y in runs:
        _, out = _run(_observer(R_TRUE), y[:6000])
        means.append(out[2000:, ck.OUT_NIS].mean())
    assert np.all(np.abs(np.array(means) - 1.0) < 0.1), means


@pytest.mark.parametrize(
    "schedule",
    [CovarianceMatchingR(window=3000), SageHusaR(forgetting=0.999)],
    ids=["mehra", "sage-husa"],
)
def test_innovation_based_r_finds_the_true_r(runs, schedule):
    # started at 3 x the truth, the law ends within 10 % of the sensor's variance in every
    # one of 50 seeded runs (Mehra 1972: E[nu^2] = H P- H' + R for the optimal filter)
    obs = _observer(3 * R_TRUE, schedule)
    d0 = obs.scale[0]
    for y in runs:
        s, out = _run(obs, y)
        r_hat = s[kk.S_R + kk.RS_R] * d0**2
        assert abs(r_hat / R_TRUE - 1) < 0.1, r_hat / R_TRUE
        assert abs(out[-3000:, ck.OUT_NIS].mean() - 1) < 0.1


@pytest.mark.kernel
@pytest.mark.parametrize("law", ["mehra", "sage-husa"])
def test_adaptive_laws_against_filterpy(law):
    # the kernel's filter with the adaptive R equals filterpy's KalmanFilter stepped with
    # the NumPy form of the law (docstrings of CovarianceMatchingR and SageHusaR)
    n, window, b = 300, 10, 0.95
    sched = CovarianceMatchingR(window=window) if law == "mehra" else SageHusaR(forgetting=b)
    R0 = 3 * R_TRUE
    obs = _observer(R0, sched)
    y = _data(7, n)
    _, out = _run(obs, y)
    kf = KalmanFilter(dim_x=4, dim_z=1, dim_u=1)
    kf.F, kf.B, kf.H, kf.Q = obs.F, obs.B[:, None], obs.H[None, :], obs.Q
    kf.x, kf.P = np.zeros((4, 1)), obs.P0.copy()
    vals, r_est = [], R0
    for k in range(n):
        kf.predict(u=np.zeros((1, 1)))
        nu = y[k] - kf.x[0, 0]
        hph = kf.P[0, 0]
        vals.append(nu * nu - hph)
        if law == "mehra":
            r_k = max(np.mean(vals[-window:]), 1e-6 * R0) if k + 1 >= window else R0
        else:
            dk = (1 - b) / (1 - b ** (k + 2))
            r_est = min(max((1 - dk) * r_est + dk * vals[-1], 1e-6 * R0), 100 * R0)
            r_k = r_est
        r_k = min(r_k, 100 * R0)
        kf.R = np.array([[r_k]])
        kf.update(np.array([[y[k]]]))
        assert out[k, ck.OUT_INNOV] == pytest.approx(nu, rel=1e-6, abs=1e-18)
        assert out[k, ck.OUT_NIS] == pytest.approx(nu * nu / (hph + r_k), rel=1e-6)
        assert out[k, ck.OUT_FHAT] == pytest.approx(kf.x[2, 0], rel=1e-6, abs=1e-12)


# -- disturbance observer ----------------------------------------------------------------
DOB = DisturbanceObserver(M, KA, T, time_constant=1 / (2 * math.pi * 60.0), order=3)


def test_dob_continuous_transfer_functions_against_python_control():
    # [Q, -m s^2 Q] with Q = 1 / (tau s + 1)^3 (Umeno and Hori 1991)
    A, B, c = DOB.continuous()
    sys = control.ss(A, B, c[None, :], np.zeros((1, 2)))
    tau = DOB.time_constant
    q = control.tf([1.0], np.poly(np.full(3, -1 / tau)) * tau**3)
    for col, want in ((0, q), (1, q * control.tf([-M, 0, 0], [1]))):
        w = np.geomspace(1.0, 1e4, 30)
        got = sys[0, col].frequency_response(w).complex.ravel()
        ref = want.frequency_response(w).complex.ravel()
        assert np.allclose(got, ref, rtol=1e-9, atol=0)


@pytest.mark.kernel
@pytest.mark.parametrize("path", [0, 1], ids=["current", "position"])
def test_dob_kernel_impulse_response_is_z_times_the_zoh_transfer_function(path):
    # the kernel's response to a unit sample equals python-control's ZOH discretisation
    # of the same path advanced one step: h_k = g_{k+1} (control.c2d, method "zoh")
    A, B, c = DOB.continuous()
    g = control.c2d(control.ss(A, B[:, [path]], c[None, :], 0.0), T, method="zoh")
    n = 400
    pulse = np.zeros(n + 1)
    pulse[0] = 1.0
    g_imp = control.forced_response(g, T=np.arange(n + 1) * T, U=pulse).outputs.ravel()
    code, p, s = DOB.pack(0.0)
    u = np.zeros(n)
    y = np.zeros(n)
    if path == 0:
        u[0] = 1.0 / KA  # the kernel scales the current by k_A
    else:
        y[0] = 1.0
    out = np.zeros((n, ck.N_OUT))
    run_open(code, p, s, u, y, np.zeros(n), np.zeros(n), np.zeros(n), out)
    scale = np.max(np.abs(g_imp))
    assert np.allclose(out[:, ck.OUT_FHAT], g_imp[1:], rtol=0, atol=1e-9 * scale)


def test_dob_bandwidth_is_the_q_filters():
    # F_hat = Q F exactly for the nominal plant: the -3 dB frequency is
    # sqrt(2^(1/n) - 1) / (2 pi tau), up to the discretisation (T = 160 us, 60 Hz: < 0.5 %)
    cont = math.sqrt(2 ** (1 / 3) - 1) / (2 * math.pi * DOB.time_constant)
    assert DOB.disturbance_bandwidth_hz() == pytest.approx(cont, rel=5e-3)


def test_disturbance_response_against_python_control():
    # the composite plant + observer of bandwidth.py, rebuilt as interconnected
    # python-control systems: plant (ZOH of 1/(m s^2), force in) in series with the
    # observer's position path z c (zI - A)^-1 b_y
    A, _, b_y, c = DOB.observer_matrices()
    plant = control.c2d(control.tf([-1.0 / M], [1, 0, 0]), T, method="zoh")
    obs = control.ss(A, b_y[:, None], (c @ A)[None, :], c @ b_y, T)
    f = np.array([1.0, 10.0, 30.0, 100.0, 300.0])
    want = (plant * obs).frequency_response(2 * np.pi * f).complex.ravel()
    got = disturbance_response(DOB.observer_matrices(), M, T, f)
    assert np.allclose(got, want, rtol=1e-6)


def test_every_observer_is_matched_to_the_kalman_bandwidth():
    target = KalmanFrictionObserver.paper(STAGE).disturbance_bandwidth_hz()
    for comp in (DisturbanceObserver.for_stage(STAGE), ExtendedStateObserver.for_stage(STAGE)):
        assert comp.disturbance_bandwidth_hz() == pytest.approx(target, rel=1e-6)
    # and the Kalman's own -3 dB lies at its pole radius (Butterworth pattern, see
    # KalmanFrictionObserver.bandwidth_hz)
    assert target == pytest.approx(KalmanFrictionObserver.paper(STAGE).bandwidth_hz(), rel=0.02)


# -- extended-state observer -------------------------------------------------------------
def test_eso_poles_are_as_designed():
    # eigenvalues of (I - L H) Phi: the triple beta = exp(-omega_o T) (Gao 2003's triple
    # pole -omega_o mapped by z = e^{sT}); compared as characteristic polynomials (a
    # triple root is only resolved to eps^(1/3))
    eso = ExtendedStateObserver(M, KA, T, omega_o=2 * math.pi * 50.0)
    A, _, _, _ = eso.observer_matrices()
    beta = eso.design_pole
    assert np.allclose(np.poly(np.linalg.eigvals(A)).real, np.poly(np.full(3, beta)), atol=1e-12)
    # the gain equals python-control's Ackermann placement on the dual (Phi', (H Phi)')
    phi, _ = eso.model()
    L = np.asarray(control.acker(phi.T, (phi[0])[:, None], np.full(3, beta))).ravel()
    assert np.allclose(eso.gain(), L, rtol=1e-9)


def test_eso_estimates_a_constant_force_without_bias():
    # a constant force F on the nominal plant: f_hat -> -F/m, F_hat -> F (the ESO's
    # integrating extended state)
    eso = ExtendedStateObserver.for_stage(STAGE)
    n = 4000
    F = 0.3
    x = np.zeros(n)
    pos = vel = 0.0
    for k in range(n):
        x[k] = pos
        pos, vel = pos + vel * T - F * T * T / (2 * M), vel - F * T / M
    code, p, s = eso.pack(0.0)
    out = np.zeros((n, ck.N_OUT))
    z = np.zeros(n)
    run_open(code, p, s, z, x, z, z, np.zeros(n), out)
    assert out[-1, ck.OUT_FHAT] == pytest.approx(F, rel=1e-6)


# -- feedforward ------------------------------------------------------------------------
LUGRE = LuGre(1e5, math.sqrt(1e5), 0.4, 1.0, 1.5, 1e-3)


@pytest.mark.kernel
def test_feedforward_is_the_friction_models_response_plus_inertia():
    # F_model equals nanostage.friction.response of the same model at the same held
    # velocity; the current adds m a_ref / k_A
    ff = ModelFeedforward(M, KA, T, LUGRE)
    n = 2000
    t = np.arange(n) * T
    v = 1e-3 * np.sin(2 * np.pi * 2.0 * t)
    a = 1e-3 * 2 * np.pi * 2.0 * np.cos(2 * np.pi * 2.0 * t)
    code, p, s = ff.pack(0.0)
    out = np.zeros((n, ck.N_OUT))
    u_ff = np.zeros(n)
    run_open(code, p, s, np.zeros(n), np.zeros(n), v, a, u_ff, out)
    want = response(LUGRE, v, T)
    assert np.allclose(out[:, ck.OUT_FHAT], want, rtol=1e-12, atol=1e-15)
    assert np.allclose(u_ff, (want + M * a) / KA, rtol=1e-12, atol=1e-15)


@pytest.mark.kernel
def test_feedforward_kalman_filters_the_residual():
    # the residual observer is the plain Kalman step fed u - F_model,k-1 / k_A
    comp = FeedforwardKalman(M, KA, T, LUGRE, kalman=KalmanFrictionObserver.paper(STAGE))
    rng = np.random.default_rng(3)
    n = 500
    u = rng.normal(0, 0.1, n)
    y = np.cumsum(rng.normal(0, 1e-9, n))
    v = 1e-4 * np.sin(np.arange(n) * 0.05)
    code, p, s = comp.pack(0.0)
    out = np.zeros((n, ck.N_OUT))
    u_ff = np.zeros(n)
    run_open(code, p, s, u, y, v, np.zeros(n), u_ff, out)
    f_model = response(LUGRE, v, T)
    state = comp.kalman.init()
    for k in range(n):
        prev = f_model[k - 1] if k else 0.0
        state, _ = comp.kalman.step(state, u[k] - prev / KA, y[k])
        assert out[k, ck.OUT_FHAT] == pytest.approx(f_model[k] + state[0][2], rel=1e-9, abs=1e-12)
