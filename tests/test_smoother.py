"""RTS smoother of the friction observer's model (nanostage.identify.smoother).

References, none of them the package's own code:

* filterpy's ``KalmanFilter.batch_filter`` and ``KalmanFilter.rts_smoother`` on the same
  F, Q, H, R. filterpy's smoother ignores a control input, so the comparison uses the
  exact superposition of the linear filter: the known-input response ``x_det`` (``x_det_k =
  F x_det_{k-1} + B u_{k-1}``, ``x_det_{-1} = x0``) is removed from the measurements, filterpy
  filters and smooths the rest from ``x = 0``, and ``x_det`` is added back. With a constant
  R the covariances do not depend on the input, so this is the same estimator;
* a plain NumPy twin: the forward pass through ``KalmanFrictionObserver.step`` (the public
  pure step) and the RTS recursion with ``numpy.linalg.solve`` in SI units;
* exact samples of a mass with a known friction force (closed-form zero-order hold), for
  the claim that smoothing lowers the error of the friction estimate.
"""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from nanostage.compensators import KalmanFrictionObserver, VelocityScaledR
from nanostage.identify.smoother import kalman_filter, rts_smoother, spd_solve


def zoh(m: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form ZOH of ``d/dt [x, v, F, F'] = [v, (u - F)/m, F', 0]`` (A nilpotent)."""
    F = np.array(
        [
            [1.0, T, -(T**2) / (2 * m), -(T**3) / (6 * m)],
            [0.0, 1.0, -T / m, -(T**2) / (2 * m)],
            [0.0, 0.0, 1.0, T],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    return F, np.array([T**2 / (2 * m), T / m, 0.0, 0.0])


def plant(m, T, force, friction, noise, seed):
    """Position samples of ``m dv/dt = u - F`` with ``u`` and ``F`` held over each period;
    ``position[k]`` before period ``k``'s input acts (the observer's convention)."""
    F, B = zoh(m, T)
    rng = np.random.default_rng(seed)
    s = np.zeros(4)
    pos = np.empty(force.size)
    for k in range(force.size):
        pos[k] = s[0]
        s[2], s[3] = friction[k], 0.0
        s = F @ s + B * force[k]
    return pos + noise * rng.standard_normal(pos.size)


def make_case(n=1500, seed=0, schedule=None):
    m, T = 2.0, 1e-3
    rng = np.random.default_rng(seed)
    t = np.arange(n) * T
    force = 3.0 * np.sin(2 * np.pi * 2.0 * t) + 0.3 * rng.standard_normal(n)
    friction = 0.8 * np.tanh(np.sin(2 * np.pi * 2.0 * t) * 20) + 0.2 * np.sin(2 * np.pi * 7 * t)
    z = plant(m, T, force, friction, 1e-7, seed)
    obs = KalmanFrictionObserver(
        m,
        1.0,
        T,
        Q=[1e-16, 1e-10, 1e-2, 1e-3],
        R=1e-14,
        x0=[0.0, 0.0, 0.1, 0.0],
        P0=np.diag([1e-12, 1e-4, 4.0, 1.0]),
        r_schedule=schedule,
    )
    return obs, force, z, friction


def filterpy_reference(obs, u, z):
    n = z.size
    u_prev = np.concatenate(([0.0], u[:-1]))
    x_det = np.empty((n, 4))
    xd = np.array(obs.x0)
    for k in range(n):
        xd = obs.F @ xd + obs.B * u_prev[k]
        x_det[k] = xd
    kf = KalmanFilter(dim_x=4, dim_z=1)
    kf.F = np.array(obs.F)
    kf.H = np.array(obs.H).reshape(1, 4)
    kf.Q = np.array(obs.Q)
    kf.R = np.array([[obs.R]])
    kf.P = np.array(obs.P0)
    kf.x = np.zeros((4, 1))
    mu, cov, _, _ = kf.batch_filter((z - x_det[:, 0]).reshape(n, 1, 1))
    xs, Ps, _, _ = kf.rts_smoother(mu, cov)
    return mu[:, :, 0] + x_det, cov, xs[:, :, 0] + x_det, Ps


def numpy_twin(obs, u, z):
    """Forward with the public pure ``step``, backward RTS with ``numpy.linalg.solve``."""
    n = z.size
    state = obs.init()
    u_prev = np.concatenate(([0.0], u[:-1]))
    xf, Pf = np.empty((n, 4)), np.empty((n, 4, 4))
    for k in range(n):
        state, _ = obs.step(state, u_prev[k], z[k])
        xf[k], Pf[k] = state
    xs, Ps = xf.copy(), Pf.copy()
    for k in range(n - 2, -1, -1):
        # x- = F x + B u_k ; P- = F P F' + Q ; C = P F' P-^-1
        xp = obs.F @ xf[k] + obs.B * u_prev[k + 1]
        Pp = obs.F @ Pf[k] @ obs.F.T + obs.Q
        d = np.sqrt(np.diag(Pp))
        C = np.linalg.solve(Pp / np.outer(d, d), (obs.F @ Pf[k]) / d[:, None]).T / d[None, :]
        xs[k] = xf[k] + C @ (xs[k + 1] - xp)
        Ps[k] = Pf[k] + C @ (Ps[k + 1] - Pp) @ C.T
    return xf, xs, Ps


def rel_err(a, b):
    """Largest error per state relative to the state's largest magnitude."""
    return np.max(np.abs(a - b), axis=0) / np.max(np.abs(b), axis=0)


@pytest.mark.kernel
def test_smoother_agrees_with_filterpy():
    obs, u, z, _ = make_case(n=1200)
    res = rts_smoother(obs, u, z)
    xf_ref, _, xs_ref, Ps_ref = filterpy_reference(obs, u, z)
    # achieved: ~1e-13 (x) to ~1e-10 (dF/dt) for both passes
    assert np.all(rel_err(res.filtered, xf_ref) < 1e-8)
    assert np.all(rel_err(res.smoothed, xs_ref) < 1e-8)
    std_ref = np.sqrt(np.diagonal(Ps_ref, axis1=1, axis2=2))
    assert np.all(rel_err(res.smoothed_std, std_ref) < 1e-8)


@pytest.mark.kernel
@pytest.mark.parametrize("adaptive", [False, True])
def test_forward_pass_is_the_observers_run_and_smoother_matches_numpy_twin(adaptive):
    schedule = VelocityScaledR(reference_velocity=1e-2) if adaptive else None
    obs, u, z, _ = make_case(n=800, seed=3, schedule=schedule)
    res = rts_smoother(obs, u, z)
    # the same compiled step as the closed loop: bit for bit
    assert np.array_equal(res.filtered, obs.run(u, z))
    xf, xs, Ps = numpy_twin(obs, u, z)
    assert np.all(rel_err(res.filtered, xf) < 1e-10)
    assert np.all(rel_err(res.smoothed, xs) < 1e-8)
    std = np.sqrt(np.diagonal(Ps, axis1=1, axis2=2))
    assert np.all(rel_err(res.smoothed_std, std) < 1e-8)


@pytest.mark.kernel
def test_innovation_variance_and_likelihood_against_filterpy():
    obs, u, z, _ = make_case(n=600, seed=5)
    res = kalman_filter(obs, u, z)
    kf = KalmanFilter(dim_x=4, dim_z=1, dim_u=1)
    kf.F, kf.B = np.array(obs.F), np.array(obs.B).reshape(4, 1)
    kf.H, kf.Q = np.array(obs.H).reshape(1, 4), np.array(obs.Q)
    kf.R, kf.P, kf.x = np.array([[obs.R]]), np.array(obs.P0), np.array(obs.x0).reshape(4, 1)
    S, ll = np.empty(z.size), 0.0
    u_prev = np.concatenate(([0.0], u[:-1]))
    for k in range(z.size):
        kf.predict(u=np.array([[u_prev[k]]]))
        kf.update(np.array([[z[k]]]))
        S[k] = kf.S[0, 0]
        ll += -0.5 * (np.log(2 * np.pi * S[k]) + kf.y[0, 0] ** 2 / S[k])
    assert np.max(np.abs(res.innovation_variance / S - 1)) < 1e-9
    assert res.log_likelihood() == pytest.approx(ll, rel=1e-9)
    assert np.array_equal(res.smoothed, res.filtered)


def test_smoother_beats_the_filter_on_known_friction():
    """Both estimate a known friction from exact plant samples; the smoother, which sees
    the future too, removes the filter's lag."""
    obs, u, z, friction = make_case(n=3000, seed=7)
    res = rts_smoother(obs, u, z)
    # the model's F_k acts over period k -> k + 1: friction[k]; the filter, which has seen
    # only z_0..z_k, lags it, the smoother (z_{k+1} onwards too) does not
    truth = friction
    sl = slice(200, None)  # after the start-up from the prior
    e_f = np.sqrt(np.mean((res.filtered[sl, 2] - truth[sl]) ** 2))
    e_s = np.sqrt(np.mean((res.smoothed[sl, 2] - truth[sl]) ** 2))
    # achieved: filter 0.10 N, smoother 0.027 N RMS on a 0.8 N friction
    assert e_s < 0.5 * e_f
    # the smoother's stated uncertainty is not smaller than its error would justify
    assert e_s < 3 * float(np.median(res.smoothed_std[sl, 2]))


def test_smoothed_covariance_never_exceeds_the_filtered_one():
    obs, u, z, _ = make_case(n=1500, seed=11)
    res = rts_smoother(obs, u, z)
    # P_k|N <= P_k|k (more data never adds uncertainty); rounding margin 1e-9
    assert np.all(res.smoothed_std <= res.filtered_std * (1 + 1e-9))
    # the last sample has no future: smoothed = filtered
    assert np.array_equal(res.smoothed[-1], res.filtered[-1])


@pytest.mark.kernel
def test_spd_solve_equals_numpy_and_handles_a_zero_variance_state():
    rng = np.random.default_rng(2)
    for _ in range(50):
        A = rng.standard_normal((4, 4))
        A = A @ A.T + 1e-3 * np.eye(4)
        D = np.diag(10.0 ** rng.uniform(-8, 8, 4))
        A = D @ A @ D
        Bm = rng.standard_normal((4, 4))
        out = np.empty((4, 4))
        spd_solve(A, Bm, out)
        # reference: numpy on the Jacobi-scaled system, A = S C S, A^-1 B = S^-1 C^-1 S^-1 B
        s = np.sqrt(np.diag(A))
        ref = np.linalg.solve(A / np.outer(s, s), Bm / s[:, None]) / s[:, None]
        assert np.allclose(out * s[:, None], ref * s[:, None], rtol=1e-10, atol=1e-12)
    # a state with zero variance: the pseudo-inverse has a zero row and column there
    A = np.diag([2.0, 3.0, 5.0, 0.0])
    out = np.empty((4, 4))
    spd_solve(A, np.eye(4), out)
    assert np.allclose(out, np.linalg.pinv(A), atol=1e-15)


def test_zero_process_noise_on_the_friction_rate_keeps_it_at_zero():
    obs, u, z, _ = make_case(n=500)
    obs = KalmanFrictionObserver(
        obs.mass,
        1.0,
        obs.period,
        Q=[0.0, 0.0, 1e-2, 0.0],
        R=1e-14,
        P0=np.diag([1e-14, 1e-4, 4.0, 0.0]),
    )
    res = rts_smoother(obs, u, z)
    assert np.all(np.isfinite(res.smoothed))
    assert np.all(res.smoothed[:, 3] == 0.0)


def test_bad_input_is_refused():
    obs, u, z, _ = make_case(n=50)
    with pytest.raises(ValueError, match="length of current"):
        rts_smoother(obs, u, z[:-1])
    with pytest.raises(ValueError, match="observer must be"):
        rts_smoother("kalman", u, z)
    with pytest.raises(ValueError, match="position must hold only finite"):
        rts_smoother(obs, u, np.where(np.arange(50) == 7, np.nan, z))
