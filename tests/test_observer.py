"""Kalman-filter friction observer (nanostage.compensators) against independent references.

The founding paper ([1] in ``KalmanFrictionObserver``): A. Amthor, S. Zschaeck, C. Ament,
"Position control on nanometer scale based on an adaptive friction compensation scheme",
IECON 2008. Its model (eq. 6): ``dx/dt = v``, ``m dv/dt = k_A i - F``, ``dF/dt = F'``,
``dF'/dt = w``, position measured; its tuning ``Q = diag(100, 1e20, 1e35, 1e20)``,
``R = 1e27`` in nm, nm/s, nN, nN/s (variances).

References used below, none of them the package's own code:

* the closed form of the zero-order-hold discretisation of that model (derived below) and
  ``scipy.signal.cont2discrete(..., method="zoh")``;
* ``filterpy.kalman.KalmanFilter`` (``predict(u)``, ``update(z)``, Joseph form);
* ``scipy.linalg.solve_discrete_are`` for the stationary gain;
* the symmetric-root-locus (Chang-Letov) asymptote: a triple integrator whose top state
  is a random walk, measured at the bottom, has stationary Kalman poles on a circle of
  radius ``w0 = (q / r)^(1/6)`` in a third-order Butterworth pattern;
* exact samples of a mass with a known friction force.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from scipy import linalg, signal

import nanostage
from nanostage.compensators import (
    ConstantR,
    KalmanFrictionObserver,
    VelocityScaledR,
    continuous_model,
    discretize,
)
from nanostage.compensators._kernels import kalman as _kernels
from nanostage.compensators.schedules import pack_schedule

EPS = np.finfo(float).eps
# the R laws here keep no state of their own
NO_STATE = np.zeros(0)


def default_stage() -> nanostage.Stage:
    """``Stage.default()``; a Coulomb stand-in with its mass and force constant if the
    default friction model cannot be built (it is someone else's work in progress)."""
    try:
        return nanostage.Stage.default()
    except Exception:  # pragma: no cover - only while GMS is unfinished
        return nanostage.Stage(
            mass=10.0,
            force_constant=10.0,
            friction=nanostage.friction.Coulomb(coulomb_force=0.2),
        )


def zoh_closed_form(m: float, ka: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH discretisation of ``d/dt [x, v, F, F'] = A [x, v, F, F'] + b i``, by hand.

    ``A`` has ``A01 = 1``, ``A12 = -1/m``, ``A23 = 1`` and is nilpotent: ``A^2`` has
    ``(A^2)02 = (A^2)13 = -1/m``, ``A^3`` only ``(A^3)03 = -1/m``, ``A^4 = 0``. Hence

    ``F = e^{AT} = I + A T + A^2 T^2/2 + A^3 T^3/6``
    ``  = [[1, T, -T^2/(2m), -T^3/(6m)], [0, 1, -T/m, -T^2/(2m)], [0, 0, 1, T], [0, 0, 0, 1]]``

    and with ``b = [0, k_A/m, 0, 0]``, ``A b = [k_A/m, 0, 0, 0]``, ``A^2 b = 0``:

    ``B = int_0^T e^{A s} b ds = (T I + A T^2/2) b = [k_A T^2/(2m), k_A T/m, 0, 0]``.

    Check: a constant current from rest gives ``x = k_A i t^2/(2m)``, ``v = k_A i t/m``,
    the first column of ``B`` times ``i`` at ``t = T``. The paper prints ``B[0] = T^2/(2m)``
    without ``k_A``; dimensionally it must carry ``k_A`` like ``B[1]``.
    """
    F = np.array(
        [
            [1.0, T, -(T**2) / (2 * m), -(T**3) / (6 * m)],
            [0.0, 1.0, -T / m, -(T**2) / (2 * m)],
            [0.0, 0.0, 1.0, T],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    B = np.array([ka * T**2 / (2 * m), ka * T / m, 0.0, 0.0])
    return F, B


def plant_samples(m, ka, T, current, friction, noise=0.0, seed=0):
    """Exact position samples of ``m dv/dt = k_A i - F`` with ``i`` and ``F`` held over
    each period (closed-form ZOH above); ``position[k]`` is taken before period ``k``'s
    input acts, matching the observer's predict(``current[k-1]``)/update(``position[k]``).
    """
    F, B = zoh_closed_form(m, ka, T)
    rng = np.random.default_rng(seed)
    s = np.zeros(4)
    pos = np.empty(current.size)
    vel = np.empty(current.size)
    for k in range(current.size):
        pos[k] = s[0]
        vel[k] = s[1]
        s[2], s[3] = friction[k], 0.0
        s = F @ s + B * current[k]
    return pos + noise * rng.standard_normal(pos.size), vel


def filterpy_run(obs: KalmanFrictionObserver, current, position, schedule=None):
    """The same filter written with filterpy: predict(u_{k-1}), then update(z_k)."""
    kf = KalmanFilter(dim_x=4, dim_z=1, dim_u=1)
    kf.F = np.array(obs.F)
    kf.B = np.array(obs.B).reshape(4, 1)
    kf.H = np.array(obs.H).reshape(1, 4)
    kf.Q = np.array(obs.Q)
    kf.R = np.array([[obs.R]])
    kf.P = np.array(obs.P0)
    kf.x = np.array(obs.x0).reshape(4, 1)
    out = np.empty((position.size, 4))
    u_prev = 0.0
    for k in range(position.size):
        kf.predict(u=np.array([[u_prev]]))
        if schedule is not None:
            # documented law: R_k = R min(1 + (|v_pred| / v_ref)^n, max_factor)
            kf.R = np.array([[obs.R * schedule.factor(kf.x[1, 0])]])
        kf.update(position[k])
        out[k] = kf.x[:, 0]
        u_prev = current[k]
    return out


def naive_step(F, B, Q, R, x, P, u, z, joseph):
    """Plain numpy Kalman step in SI (the obvious twin of ``kf_step``)."""
    H = np.array([1.0, 0.0, 0.0, 0.0])
    # x = F x + B u ; P = F P F' + Q
    x = F @ x + B * u
    P = F @ P @ F.T + Q
    # K = P H' / (H P H' + R)
    K = P @ H / (H @ P @ H + R)
    x = x + K * (z - H @ x)
    IKH = np.eye(4) - np.outer(K, H)
    # Joseph: P = (I - K H) P (I - K H)' + K R K' ; naive: P = (I - K H) P
    P = IKH @ P @ IKH.T + R * np.outer(K, K) if joseph else IKH @ P
    return x, P


def dare_gain(F, Q, R):
    """Stationary gain from scipy's DARE: the filter Riccati equation is the control one
    with ``A = F'``, ``B = H'``; ``K = P H' / (H P H' + R)``; also the normalised residual."""
    H = np.array([[1.0, 0.0, 0.0, 0.0]])
    P = linalg.solve_discrete_are(F.T, H.T, Q, np.array([[R]]))
    Pn = F @ (P - np.outer(P[:, 0], P[0, :]) / (P[0, 0] + R)) @ F.T + Q
    sd = np.sqrt(np.diag(P))
    residual = np.max(np.abs(Pn - P) / np.outer(sd, sd))
    return P[:, 0] / (P[0, 0] + R), residual


def scaled(obs: KalmanFrictionObserver, R=None):
    """``(D^-1 F D, D^-1 Q D^-1, R / d0^2, d)`` with ``d = sqrt(diag(Q))``, written out."""
    d = np.sqrt(np.diag(obs.Q))
    R = obs.R if R is None else R
    return obs.F * d[None, :] / d[:, None], obs.Q / np.outer(d, d), R / d[0] ** 2, d


def error_poles(obs: KalmanFrictionObserver, K: np.ndarray) -> np.ndarray:
    """``s = ln(z) / T`` of the eigenvalues ``z`` of ``(I - K H) F``."""
    z = np.linalg.eigvals((np.eye(4) - np.outer(K, [1.0, 0, 0, 0])) @ obs.F)
    return np.log(z.astype(complex)) / obs.period


def butterworth3_step(w0: float, t: np.ndarray) -> np.ndarray:
    """Step response of ``w0^3 / ((s + w0)(s^2 + w0 s + w0^2))`` (partial fractions:
    ``1/s - 1/(s + w0) - w0 / ((s + w0/2)^2 + 3 w0^2/4)``)."""
    return (
        1.0
        - np.exp(-w0 * t)
        - 2.0 / math.sqrt(3.0) * np.exp(-w0 * t / 2) * np.sin(math.sqrt(3.0) / 2 * w0 * t)
    )


# ------------------------------------------------------------------ 1. ZOH discretisation


@pytest.mark.parametrize(
    ("m", "ka", "T"), [(10.0, 10.0, 1.6e-4), (0.05, 3.0, 1e-5), (1000.0, 50.0, 1e-3)]
)
def test_discretize_equals_the_closed_form_and_cont2discrete(m, ka, T):
    F, B = discretize(m, ka, T)
    Fc, Bc = zoh_closed_form(m, ka, T)
    # entries of very different size (T^3/6m ~ 1e-14 next to 1): compare each to itself
    np.testing.assert_allclose(F, Fc, rtol=4 * EPS, atol=0.0)
    np.testing.assert_allclose(B, Bc, rtol=4 * EPS, atol=0.0)
    assert np.all(F[Fc == 0.0] == 0.0) and np.all(B[2:] == 0.0)
    A, b = continuous_model(m, ka)
    Fd, Bd, _, _, _ = signal.cont2discrete(
        (A, b[:, None], np.eye(4)[:1], np.zeros((1, 1))), T, method="zoh"
    )
    np.testing.assert_allclose(F, Fd, rtol=4 * EPS, atol=0.0)
    np.testing.assert_allclose(B, Bd[:, 0], rtol=4 * EPS, atol=0.0)
    # achieved: F and B within 1 ulp of the closed form, bit-identical to cont2discrete


def test_input_vector_carries_the_force_constant():
    # the paper's printed B[0] = T^2/(2m) lacks k_A: doubling k_A must double all of B
    B1 = discretize(10.0, 1.0, 1e-4)[1]
    B2 = discretize(10.0, 2.0, 1e-4)[1]
    np.testing.assert_allclose(B2, 2.0 * B1, rtol=4 * EPS, atol=0.0)
    assert B1[0] == pytest.approx(1e-8 / 20.0, rel=4 * EPS)


def test_zoh_is_step_invariant():
    # a constant current from rest: the sampled model must give the exact continuous
    # motion of a mass, x = k_A i t^2 / (2m), v = k_A i t / m, at every sample instant
    m, ka, T, i = 10.0, 10.0, 1.6e-4, 0.3
    F, B = discretize(m, ka, T)
    s = np.zeros(4)
    n = np.arange(1, 2001)
    x = np.empty(n.size)
    v = np.empty(n.size)
    for k in range(n.size):
        s = F @ s + B * i
        x[k], v[k] = s[0], s[1]
    t = n * T
    # rounding grows like k eps over k steps; 2000 steps
    np.testing.assert_allclose(x, ka * i * t**2 / (2 * m), rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(v, ka * i * t / m, rtol=1e-12, atol=0.0)
    # with a constant friction force F0 too: x = (k_A i - F0) t^2 / (2m)
    s = np.array([0.0, 0.0, 0.7, 0.0])
    for _ in range(500):
        s = F @ s + B * i
    assert s[0] == pytest.approx((ka * i - 0.7) * (500 * T) ** 2 / (2 * m), rel=1e-12)


# ------------------------------------------------------------------- 2. against filterpy


def _filterpy_data(stage, n):
    """50,000 samples (8 s): current and friction sweep the speed through the schedule's
    reference velocity (2e-5 m/s) up to its cap; sensor noise 0.3 nm."""
    T = 1.0 / stage.control_rate
    t = np.arange(n) * T
    current = 0.03 * np.sin(2 * np.pi * 0.5 * t) + 0.002 * np.sin(2 * np.pi * 13.0 * t)
    friction = 0.2 * np.sin(2 * np.pi * 0.5 * t + 0.3) + 0.02 * np.sin(2 * np.pi * 40.0 * t)
    pos, vel = plant_samples(
        stage.mass, stage.force_constant, T, current, friction, noise=0.3e-9, seed=3
    )
    return current, pos, vel


@pytest.mark.parametrize("adaptive", [False, True], ids=["constant-R", "velocity-scaled-R"])
def test_run_agrees_with_filterpy_on_a_long_sequence(adaptive):
    stage = default_stage()
    obs = KalmanFrictionObserver.paper(stage, adaptive=adaptive)
    current, pos, vel = _filterpy_data(stage, 50_000)
    if adaptive:
        # the data must exercise the schedule: factor from ~1 up to its cap
        factor = obs.r_schedule.factor(vel)
        assert factor.min() < 1.01 and factor.max() == obs.r_schedule.max_factor
    est = obs.run(current, pos)
    ref = filterpy_run(obs, current, pos, obs.r_schedule if adaptive else None)
    rel = np.max(np.abs(est - ref), axis=0) / np.max(np.abs(ref), axis=0)
    # achieved (of each signal's peak): constant R 1.6e-15 (x), 1.5e-12 (v), 4.8e-11 (F),
    # 4.3e-11 (dF/dt); velocity-scaled R (at its cap in 62 % of the samples) 2.7e-15,
    # 5.9e-13, 8.9e-12, 8.3e-12
    assert np.all(rel < 1e-9), rel


# ------------------------------------------------------------- 3. pure step versus run


@pytest.mark.kernel
@pytest.mark.parametrize("adaptive", [False, True])
def test_init_and_step_agree_with_run(adaptive):
    stage = default_stage()
    obs = KalmanFrictionObserver.paper(stage, adaptive=adaptive)
    current, pos, _ = _filterpy_data(stage, 1500)
    est, innov = obs.run(current, pos, return_innovation=True)
    state = obs.init()
    x0_before, P0_before = (a.copy() for a in state)
    states = np.empty((pos.size, 4))
    innovations = np.empty(pos.size)
    u_prev = 0.0
    for k in range(pos.size):
        new_state, innovations[k] = obs.step(state, u_prev, pos[k])
        if k == 0:
            # pure: the state passed in is left as it was
            np.testing.assert_array_equal(state[0], x0_before)
            np.testing.assert_array_equal(state[1], P0_before)
        state = new_state
        states[k] = state[0]
        u_prev = current[k]
    rel = np.max(np.abs(states - est), axis=0) / np.max(np.abs(est), axis=0)
    # achieved: <= 1.2e-13 (dF/dt), 4e-14 (F); step rescales x and P each call, run
    # stays in scaled units
    assert np.all(rel < 1e-12), rel
    assert np.max(np.abs(innovations - innov)) <= 1e-12 * np.max(np.abs(innov))
    # the posterior covariance is a covariance: symmetric, positive definite
    P = state[1]
    assert np.array_equal(P, P.T)
    sd = np.sqrt(np.diag(P))
    assert np.linalg.eigvalsh(P / np.outer(sd, sd)).min() > 0.0


@pytest.mark.kernel
@pytest.mark.parametrize("adaptive", [False, True])
def test_kf_step_equals_its_numpy_twin(adaptive):
    # the compiled step (scaled units) against the plain SI numpy step above, the schedule
    # law written out: R_k = R min(1 + (|v_pred| / v_ref)^n, max_factor)
    sched = VelocityScaledR(reference_velocity=1e-4, exponent=2.0, max_factor=50.0)
    obs = KalmanFrictionObserver(
        10.0, 10.0, 1.6e-4, Q=Q_WELL, R=1e-19, r_schedule=sched if adaptive else None
    )
    T = obs.period
    t = np.arange(2000) * T
    current = 0.05 * np.sin(2 * np.pi * 10.0 * t)
    friction = 0.1 * np.sign(current)
    pos, _ = plant_samples(10.0, 10.0, T, current, friction, noise=1e-9, seed=5)
    Fs, Bs, Qs, r, d = obs.packed()
    x, P = obs.x0 / d, obs.P0 / np.outer(d, d)
    xn, Pn = np.array(obs.x0), np.array(obs.P0)
    tmp = np.empty((4, 4))
    got = np.empty((pos.size, 4))
    ref = np.empty((pos.size, 4))
    u_prev = 0.0
    for k in range(pos.size):
        _kernels.kf_step(Fs, Bs, Qs, r, NO_STATE, d, x, P, u_prev, pos[k] / d[0], tmp)
        v_pred = (obs.F @ xn + obs.B * u_prev)[1]
        Rk = obs.R * min(1.0 + (abs(v_pred) / 1e-4) ** 2, 50.0) if adaptive else obs.R
        xn, Pn = naive_step(obs.F, obs.B, obs.Q, Rk, xn, Pn, u_prev, pos[k], joseph=True)
        got[k], ref[k] = x * d, xn
        u_prev = current[k]
    rel = np.max(np.abs(got - ref), axis=0) / np.max(np.abs(ref), axis=0)
    # rounding of x (eps |x| ~ 2e-19 m) reaches F through K_F ~ 3e6 N/m: ~7e-13 N, 7e-12
    # of the 0.1 N peak. Achieved (of each peak): 3e-16 (x), 1.3e-13 (v), 7e-12 (F), 5e-12
    assert np.all(rel < 1e-10), rel
    # achieved 3e-15 (constant R), 1.3e-13 (scheduled)
    np.testing.assert_allclose(P * np.outer(d, d), Pn, rtol=1e-11, atol=0.0)


def test_init_returns_copies_and_x0_is_not_aliased():
    x0 = np.array([1e-6, 0.0, 0.1, 0.0])
    obs = KalmanFrictionObserver(10.0, 10.0, 1.6e-4, Q=[1e-20, 1e-12, 1e-4, 1e2], R=1e-19, x0=x0)
    # the observer keeps its own frozen copy (it used to freeze the caller's array)
    assert x0.flags.writeable and obs.x0 is not x0
    x, P = obs.init()
    x[0] = 5.0
    P[0, 0] = 5.0
    assert obs.x0[0] == 1e-6 and obs.P0[0, 0] == 1e-20


# ------------------------------------------------------------ 4. numerical robustness

Q_WIDE = np.diag([1e-20, 1e-12, 1e6, 1e10])  # m^2, m^2/s^2, N^2, N^2/s^2 per step


def _joseph_covariances(obs, current, position):
    """Posterior ``P`` (SI) after every step of the compiled kernel."""
    Fs, Bs, Qs, r, d = obs.packed()
    x = obs.x0 / d
    P = obs.P0 / np.outer(d, d)
    tmp = np.empty((4, 4))
    out = np.empty((position.size, 4, 4))
    u_prev = 0.0
    for k in range(position.size):
        _kernels.kf_step(Fs, Bs, Qs, r, NO_STATE, d, x, P, u_prev, position[k] / d[0], tmp)
        out[k] = P
        u_prev = current[k]
    return out * np.outer(d, d), x * d


def _naive_covariances(obs, current, position, joseph=False):
    x, P = np.array(obs.x0), np.array(obs.P0)
    out = np.empty((position.size, 4, 4))
    u_prev = 0.0
    for k in range(position.size):
        x, P = naive_step(obs.F, obs.B, obs.Q, obs.R, x, P, u_prev, position[k], joseph)
        out[k] = P
        u_prev = current[k]
    return out, x


def _min_correlation_eigenvalue(P):
    """Smallest eigenvalue of ``D^-1 sym(P) D^-1`` per step; -inf where a variance <= 0."""
    var = np.diagonal(P, axis1=1, axis2=2)
    ok = np.all(var > 0, axis=1)
    sd = np.sqrt(np.where(var > 0, var, 1.0))
    C = 0.5 * (P + P.transpose(0, 2, 1)) / (sd[:, :, None] * sd[:, None, :])
    lam = np.linalg.eigvalsh(np.where(np.isfinite(C), C, 0.0)).min(axis=1)
    return np.where(ok, lam, -np.inf)


def _wide_data(n, seed=0):
    rng = np.random.default_rng(seed)
    return 0.1 * rng.standard_normal(n), 1e-9 * np.cumsum(rng.standard_normal(n))


def test_joseph_form_keeps_p_symmetric_and_positive_definite_over_1e5_steps():
    # 1e-20 m^2 next to 1e10 N^2/s^2 (30 decades), R = 1e-19 m^2
    obs = KalmanFrictionObserver(10.0, 10.0, 1.6e-4, Q=Q_WIDE, R=1e-19)
    current, position = _wide_data(100_000)
    P, x = _joseph_covariances(obs, current, position)
    assert np.all(np.isfinite(P)) and np.all(np.isfinite(x))
    assert np.array_equal(P, P.transpose(0, 2, 1))  # exactly symmetric at every step
    lam = _min_correlation_eigenvalue(P)
    assert lam.min() > 0.1  # achieved 0.29 (the stationary correlation structure)
    # the plain numpy twin with the naive update P = (I - K H) P
    Pn, xn = _naive_covariances(obs, current, position)
    asym = np.abs(Pn - Pn.transpose(0, 2, 1)) / np.sqrt(
        np.abs(
            np.diagonal(Pn, axis1=1, axis2=2)[:, :, None]
            * np.diagonal(Pn, axis1=1, axis2=2)[:, None, :]
        )
    )
    # honest finding: here the naive form is adequate too - it stays positive definite
    # (same smallest correlation eigenvalue) and is asymmetric only at the 1e-10 level
    # (achieved 7.6e-11); the estimates agree to 2.7e-11 of each state's peak
    assert np.min(_min_correlation_eigenvalue(Pn)) == pytest.approx(lam.min(), rel=1e-6)
    assert 0.0 < asym.max() < 1e-8
    est = obs.run(current, position)
    assert np.all(np.abs(xn - est[-1]) <= 1e-9 * np.max(np.abs(est), axis=0))


def test_joseph_form_is_needed_once_r_is_below_rounding_of_the_prior():
    # R below eps * (H P- H'): the gain on x rounds to exactly 1 and the naive update
    # P00 = (1 - K0) P00 cancels to 0 (P singular); Joseph gives P00 = (1-K0)^2 P00 + K0^2 R
    obs = KalmanFrictionObserver(10.0, 10.0, 1.6e-4, Q=Q_WIDE, R=1e-30)
    prior00 = (obs.F @ obs.P0 @ obs.F.T + obs.Q)[0, 0]  # first prior variance of x
    assert obs.R < 1e-2 * EPS * prior00
    current, position = _wide_data(2000, seed=1)
    P, _ = _joseph_covariances(obs, current, position)
    assert np.array_equal(P, P.transpose(0, 2, 1))
    assert np.all(np.diagonal(P, axis1=1, axis2=2) > 0)
    assert _min_correlation_eigenvalue(P).min() > 0.0
    np.testing.assert_allclose(P[:, 0, 0], obs.R, rtol=1e-6)  # P00 = R when K0 = 1
    with np.errstate(all="ignore"):
        Pn, _ = _naive_covariances(obs, current, position)
    assert np.min(_min_correlation_eigenvalue(Pn)) == -np.inf  # a variance <= 0 (here 0)
    # the numpy Joseph twin behaves like the kernel
    Pj, _ = _naive_covariances(obs, current, position, joseph=True)
    assert _min_correlation_eigenvalue(Pj).min() > 0.0


# ------------------------------------------------------------------- 5. steady state

Q_WELL = [1e-22, 1e-16, 1e-6, 1e-2]  # all four states driven: no near-unit-circle mode


def _run_final_gain(obs, n, R=None):
    """Gain the compiled ``run_filter`` has reached after ``n`` samples.

    For the optimal gain ``P+ H' = K R`` (from ``P+ = (I - K H) P-``), so the last
    posterior covariance gives ``K = P+[:, 0] / R``.
    """
    obs_r = (
        obs
        if R is None
        else KalmanFrictionObserver(obs.mass, obs.force_constant, obs.period, Q=obs.Q, R=R)
    )
    Fs, Bs, Qs, r, d = obs_r.packed()
    x = obs_r.x0 / d
    P = obs_r.P0 / np.outer(d, d)
    zeros = np.zeros(n)
    _kernels.run_filter(
        Fs, Bs, Qs, r, NO_STATE, d, x, P, zeros, zeros, np.empty((n, 4)), np.empty(n)
    )
    return P[:, 0] / r[_kernels.R_BASE] * d / d[0]


def test_steady_state_gain_equals_scipy_dare_in_a_well_scaled_case():
    obs = KalmanFrictionObserver(10.0, 10.0, 1.6e-4, Q=Q_WELL, R=1e-19)
    K = obs.steady_state_gain()
    # scipy's DARE on the scaled system D^-1 F D (d = sqrt(diag Q)); in SI, with entries
    # from 1e-22 to 1e-2, scipy returns a wrong solution here (residual 0.4)
    Fs, Qs, Rs, d = scaled(obs)
    Ks, residual = dare_gain(Fs, Qs, Rs)
    assert residual < 1e-12  # scipy succeeded (achieved 9e-14)
    np.testing.assert_allclose(K, Ks * d / d[0], rtol=1e-10)  # achieved 3e-13
    # and the gain the filter converges to (10,000 samples, all modes settled)
    np.testing.assert_allclose(_run_final_gain(obs, 10_000), K, rtol=1e-10)  # achieved 4e-15


def test_steady_state_gain_paper_tuning_against_scipy_and_run():
    obs = KalmanFrictionObserver.paper(default_stage())
    K = obs.steady_state_gain()
    Kd, residual = dare_gain(obs.F, obs.Q, obs.R)  # SI: scipy succeeds for m = 10 kg
    assert residual < 1e-7  # achieved 9.5e-9: scipy's accuracy limits the comparison
    np.testing.assert_allclose(K[:3], Kd[:3], rtol=1e-6)  # achieved 1.3e-7
    # dF/dt is barely excited (Q_dF / Q_F = 1e-15): its mode sits at s = -3e-8 1/s
    assert K[3] == pytest.approx(Kd[3], rel=1e-4)  # achieved 2.5e-5
    # the filter reaches the x, v, F gain; K_dF needs ~1/3e-8 s (a year) and stays ~0
    Kr = _run_final_gain(obs, 50_000)
    np.testing.assert_allclose(Kr[:3], K[:3], rtol=1e-8)  # achieved 3.4e-10
    assert abs(Kr[3]) < 1e-6 * abs(K[3])


def test_steady_state_gain_converges_for_large_r():
    # regression: the former plain iteration stopped on a change test dominated by the
    # largest scaled entry and returned K_F 0.9 % (R x 1e8) to 10 % (R x 1e12) off
    obs = KalmanFrictionObserver.paper(default_stage())
    R = obs.R * 1e8
    K = obs.steady_state_gain(R)
    # bandwidth 1.36 Hz: 50,000 samples are ~ 300 time constants
    np.testing.assert_allclose(_run_final_gain(obs, 50_000, R=R)[:3], K[:3], rtol=1e-7)  # 7e-9


def test_bandwidth_of_the_paper_tuning_is_a_few_tens_of_hz():
    obs = KalmanFrictionObserver.paper(default_stage())
    bw = obs.bandwidth_hz()
    # "a few tens of Hz" (the founding paper's statement, as quoted in the project brief)
    assert 10.0 < bw < 100.0  # achieved 29.32 Hz
    # independent: poles of (I - K H) F with scipy's DARE gain, s = ln(z) / T
    Kd, _ = dare_gain(obs.F, obs.Q, obs.R)
    s_ref = error_poles(obs, Kd)
    # achieved 1.3e-7, scipy's own accuracy here (its DARE residual is 9.5e-9; its three
    # poles are not quite on one circle, the observer's agree with each other to 1e-9)
    assert bw == pytest.approx(np.max(np.abs(s_ref)) / (2 * np.pi), rel=1e-6)
    # independent: the symmetric root locus. Continuous equivalents q = Q_F / T (N^2/s),
    # r = R T (m^2 s); x''' = -w/m, so w0^6 = q / (m^2 r) = Q_F / (m^2 R T^2), the three
    # poles on |s| = w0 at 180 and +-120 degrees (Butterworth). Deviations: the velocity
    # noise ~ Q_v m^2 w0^2 / Q_F = 3e-9 and the sampling, observed to scale ~ (w0 T)^4.
    T = obs.period
    w0 = (obs.Q[2, 2] / (obs.mass**2 * obs.R * T**2)) ** (1 / 6)
    assert bw * 2 * np.pi == pytest.approx(w0, rel=(w0 * T) ** 4)  # achieved 8e-10
    s = error_poles(obs, obs.steady_state_gain())
    fast = s[np.abs(s) > 1e-3 * w0]
    assert fast.size == 3
    np.testing.assert_allclose(np.abs(fast), w0, rtol=(w0 * T) ** 4)
    np.testing.assert_allclose(
        np.sort(np.abs(np.angle(fast))), [2 * np.pi / 3] * 2 + [np.pi], rtol=(w0 * T) ** 2
    )
    # with R x 1e12 the radius shrinks by (1e12)^(1/6) = 100
    assert obs.bandwidth_hz(obs.R * 1e12) == pytest.approx(bw / 100.0, rel=1e-6)


# --------------------------------------------------------------- 6. friction tracking


def test_friction_step_is_tracked_with_the_lag_of_its_bandwidth():
    stage = default_stage()
    obs = KalmanFrictionObserver.paper(stage)
    T = obs.period
    n, k0, step = 3000, 1000, 0.2  # friction steps by 0.2 N at sample k0
    current = np.full(n, 0.03)  # the mass accelerates throughout
    friction = np.where(np.arange(n) >= k0, step, 0.0)
    pos, _ = plant_samples(stage.mass, stage.force_constant, T, current, friction)
    est = obs.run(current, pos)
    err = est[:, 2] - friction
    # before the step the (gain-converged) estimate is exact: noise-free data, exact model
    assert np.max(np.abs(err[k0 - 200 : k0])) < 1e-9 * step  # achieved 1.4e-12
    # Butterworth-3 poles at radius w0 = 2 pi bandwidth: the slowest decay rate is w0/2,
    # time constant tau = 2 / w0 (10.9 ms); after 5 tau the error is < 2 % of the step
    w0 = 2 * np.pi * obs.bandwidth_hz()
    after = k0 + math.ceil(5 * (2 / w0) / T)
    assert np.max(np.abs(err[after:])) < 0.02 * step  # achieved 0.52 %
    # and the whole response is the Butterworth step w0^3 / ((s + w0)(s^2 + w0 s + w0^2))
    # to first order in w0 T (= 0.029; achieved 0.59 % of the step)
    t = np.arange(n - k0) * T
    dev = np.abs(est[k0:, 2] - step * butterworth3_step(w0, t))
    assert np.max(dev) < w0 * T * step


def test_slow_friction_is_tracked_with_the_butterworth_lag():
    # F = A sin(w t) with w << w0: F_hat follows with the Butterworth frequency response
    stage = default_stage()
    obs = KalmanFrictionObserver.paper(stage)
    T = obs.period
    n = 12_000
    t = np.arange(n) * T
    w = 2 * np.pi * 5.0
    amp = 0.2
    friction = amp * np.sin(w * t)
    current = 0.03 + 0.01 * np.sin(2 * np.pi * 2.0 * t)
    pos, _ = plant_samples(stage.mass, stage.force_constant, T, current, friction)
    est = obs.run(current, pos)
    w0 = 2 * np.pi * obs.bandwidth_hz()
    jw = 1j * w
    H = w0**3 / ((jw + w0) * (jw**2 + w0 * jw + w0**2))
    # friction is held over each period (ZOH): the samples lag the sine by T/2 at most
    pred = amp * np.abs(H) * np.sin(w * t + np.angle(H))
    late = t > 0.5  # start-up transient of the gain and of the filter settled
    dev = np.max(np.abs(est[late, 2] - pred[late]))
    assert dev < w0 * T * amp  # achieved 2.5e-5 of the amplitude (bound: 2.9e-2)
    # the lag is real: F_hat - F reaches 34 % of the amplitude (phase -0.34 rad at 5 Hz)
    assert np.max(np.abs(est[late, 2] - friction[late])) > 10 * dev


# ------------------------------------------------------------------------ 7. schedules


def test_velocity_scaled_r_factor_closed_form():
    sched = VelocityScaledR(reference_velocity=2e-5, exponent=2.0, max_factor=1e4)
    assert sched.factor(0.0) == 1.0
    assert sched.factor(2e-5) == pytest.approx(2.0, rel=1e-15)
    assert sched.factor(-6e-5) == pytest.approx(10.0, rel=1e-15)  # 1 + 3^2, even in v
    assert sched.factor(1.0) == 1e4  # capped: 1 + (5e4)^2 > 1e4
    cubic = VelocityScaledR(reference_velocity=1e-3, exponent=3.0, max_factor=50.0)
    v = np.linspace(-0.01, 0.01, 2001)
    np.testing.assert_allclose(
        cubic.factor(v), np.minimum(1.0 + np.abs(v / 1e-3) ** 3, 50.0), rtol=1e-15
    )
    assert isinstance(cubic.factor(1e-3), float)


def test_velocity_scaled_r_grows_with_speed_and_is_capped():
    sched = VelocityScaledR.paper()
    speed = np.geomspace(1e-9, 1.0, 5000)
    f = sched.factor(speed)
    assert np.all(np.diff(f) >= 0.0)  # non-decreasing in |v|
    assert np.all(f >= 1.0) and np.all(f <= sched.max_factor)
    assert f[-1] == sched.max_factor
    np.testing.assert_array_equal(sched.factor(-speed), f)


@pytest.mark.kernel
def test_kernel_measurement_variance_equals_factor_times_r():
    rng = np.random.default_rng(7)
    v = rng.normal(0.0, 1e-4, 2000) * rng.choice([1e-3, 1.0, 1e3], 2000)
    R = 3.7e-19
    for sched in (VelocityScaledR.paper(), VelocityScaledR(1e-6, exponent=0.5, max_factor=7.0)):
        r = pack_schedule(sched, R)
        got = np.array([_kernels.measurement_variance(r, NO_STATE, float(x)) for x in v])
        np.testing.assert_allclose(got, sched.factor(v) * R, rtol=4 * EPS)
    r = pack_schedule(ConstantR(), R)
    assert all(_kernels.measurement_variance(r, NO_STATE, float(x)) == R for x in v[:50])


def test_velocity_scaled_r_lowers_the_stationary_gain():
    obs = KalmanFrictionObserver.paper(default_stage(), adaptive=True)
    sched = obs.r_schedule
    bws = [obs.bandwidth_hz(obs.R * sched.factor(v)) for v in (0.0, 2e-5, 1e-4, 1e-2)]
    assert bws[0] == pytest.approx(obs.bandwidth_hz())
    assert all(a > b for a, b in itertools.pairwise(bws))
    # Chang-Letov: bandwidth ~ R^(-1/6); at the cap R x 1e4 -> / 1e4^(1/6)
    assert bws[-1] == pytest.approx(bws[0] / 1e4 ** (1 / 6), rel=1e-6)


# --------------------------------------------------------------------------- 8. errors

GOOD = dict(mass=10.0, force_constant=10.0, period=1.6e-4, Q=[1e-16, 1e2, 1e17, 1e2], R=1e9)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"mass": 0.0}, "mass"),
        ({"mass": -1.0}, "mass"),
        ({"mass": float("nan")}, "mass"),
        ({"force_constant": 0.0}, "force_constant"),
        ({"period": -1e-4}, "period"),
        ({"Q": [1.0, 2.0, 3.0]}, "Q"),
        ({"Q": np.eye(3)}, "Q"),
        ({"Q": np.ones((4, 4, 1))}, "Q"),
        ({"Q": "diag"}, "Q"),
        ({"Q": [[1, 0.5, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}, "Q"),  # asym.
        ({"Q": [[1, 2, 0, 0], [2, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}, "Q"),  # not PSD
        ({"Q": [[0, 1e-3, 0, 0], [1e-3, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}, "Q"),
        ({"Q": [1.0, -1.0, 1.0, 1.0]}, "Q"),
        ({"Q": [1.0, float("nan"), 1.0, 1.0]}, "Q"),
        ({"Q": [1.0, float("inf"), 1.0, 1.0]}, "Q"),
        ({"R": 0.0}, "R"),
        ({"R": -1e-19}, "R"),
        ({"R": float("nan")}, "R"),
        ({"x0": [0.0, 0.0, 0.0]}, "x0"),
        ({"x0": [0.0, 0.0, float("nan"), 0.0]}, "x0"),
        ({"P0": np.eye(3)}, "P0"),
        ({"P0": -np.eye(4)}, "P0"),
        ({"r_schedule": "velocity"}, "r_schedule"),
        ({"r_schedule": 2.0}, "r_schedule"),
    ],
)
def test_bad_parameters_raise_value_error_naming_the_field(change, field):
    with pytest.raises(ValueError, match=rf"^{field} "):
        KalmanFrictionObserver(**{**GOOD, **change})


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"reference_velocity": 0.0}, "reference_velocity"),
        ({"reference_velocity": -1e-5}, "reference_velocity"),
        ({"reference_velocity": 1e-5, "exponent": 0.0}, "exponent"),
        ({"reference_velocity": 1e-5, "exponent": 9.0}, "exponent"),
        ({"reference_velocity": 1e-5, "max_factor": 0.5}, "max_factor"),
        ({"reference_velocity": 1e-5, "max_factor": float("inf")}, "max_factor"),
    ],
)
def test_bad_schedule_raises_value_error_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=rf"^{field} "):
        VelocityScaledR(**kwargs)


def test_run_rejects_bad_sequences():
    obs = KalmanFrictionObserver(**GOOD)
    with pytest.raises(ValueError, match=r"^position must have the length of current \(3\)"):
        obs.run(np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match=r"^current "):
        obs.run(np.zeros((3, 2)), np.zeros(3))
    with pytest.raises(ValueError, match=r"^position .*nan"):
        obs.run(np.zeros(3), np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match=r"^R "):
        obs.steady_state_gain(R=-1.0)


def test_messages_quote_the_bad_value():
    with pytest.raises(ValueError, match=r"mass must be > 0 kg, got -1\.0"):
        KalmanFrictionObserver(**{**GOOD, "mass": -1.0})
    with pytest.raises(ValueError, match=r"Q must hold only finite values, got nan at \[1, 1\]"):
        KalmanFrictionObserver(**{**GOOD, "Q": [1.0, float("nan"), 1.0, 1.0]})
    with pytest.raises(ValueError, match=r"Q\[0, 1\] = 0\.5 != Q\[1, 0\] = 0\.0"):
        KalmanFrictionObserver(
            **{**GOOD, "Q": [[1, 0.5, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}
        )
    with pytest.raises(ValueError, match=r"eigenvalue -1 < 0"):
        KalmanFrictionObserver(
            **{**GOOD, "Q": [[1, 2, 0, 0], [2, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}
        )
    with pytest.raises(
        ValueError, match=r"r_schedule must be one of ConstantR, VelocityScaledR, .*, got str"
    ):
        KalmanFrictionObserver(**{**GOOD, "r_schedule": "velocity"})
