"""Compiled Kalman-filter step of the friction observer (4 states, scalar measurement).

The filter runs in scaled coordinates ``x_s = x / d`` (``d = sqrt(diag(Q))`` per state,
chosen by the public wrapper): the Kalman filter is invariant under this similarity
transform, and the scaling keeps float64 far from its range limits where SI covariances
span 1e-18 m^2 to 1e17 N^2. It does not equalise the covariances (their conditioning is
what the Joseph form is for). Measurement ``H = [1, 0, 0, 0]`` in scaled units.

Packed R schedule ``r = [kind, R, v_ref, exponent, max_factor]`` (R in scaled units):
``kind = 0`` constant; ``kind = 1`` velocity-scaled,
``R_k = R min(1 + (|v_pred| / v_ref)**exponent, max_factor)``, ``v_pred`` the predicted
velocity in SI (``x_pred[1] * d[1]``).
"""

from __future__ import annotations

from numba import njit

NX = 4
X, V, FR, DF = range(4)
R_KIND, R_BASE, R_VREF, R_EXP, R_MAX = range(5)
CONSTANT, VELOCITY_SCALED = 0, 1


@njit(cache=True)
def measurement_variance(r, v_pred):
    """Measurement variance of this step from the R schedule and the predicted velocity."""
    if r[R_KIND] == VELOCITY_SCALED:
        factor = 1.0 + (abs(v_pred) / r[R_VREF]) ** r[R_EXP]
        return r[R_BASE] * min(factor, r[R_MAX])
    return r[R_BASE]


@njit(cache=True)
def kf_step(Fm, Bm, Qm, r, d, x, P, u, z, tmp):
    """One predict(u) + update(z) of the scaled filter, in place on ``x`` and ``P``.

    ``F`` is upper triangular (the ZOH transition of a chain of integrators), which the
    products below use: entries below the diagonal are never read. ``P`` is kept exactly
    symmetric by computing its upper triangle and mirroring it. ``tmp`` is a 4x4 work
    array. Returns the innovation ``z - H x_pred`` (scaled).
    """
    # predict: x = F x + B u
    for i in range(NX):
        acc = Bm[i] * u
        for j in range(i, NX):
            acc += Fm[i, j] * x[j]
        x[i] = acc
    # P = F P F' + Q: tmp = F P, then the upper triangle of tmp F'
    for i in range(NX):
        for j in range(NX):
            acc = 0.0
            for k in range(i, NX):
                acc += Fm[i, k] * P[k, j]
            tmp[i, j] = acc
    for i in range(NX):
        for j in range(i, NX):
            acc = Qm[i, j]
            for k in range(j, NX):
                acc += tmp[i, k] * Fm[j, k]
            P[i, j] = acc
            P[j, i] = acc
    Rk = measurement_variance(r, x[V] * d[V])
    # innovation y = z - H x, S = H P H' + R, K = P H' / S
    y = z - x[0]
    S = P[0, 0] + Rk
    k0 = P[0, 0] / S
    k1 = P[1, 0] / S
    k2 = P[2, 0] / S
    k3 = P[3, 0] / S
    x[0] += k0 * y
    x[1] += k1 * y
    x[2] += k2 * y
    x[3] += k3 * y
    # Joseph form P = (I - K H) P (I - K H)' + K R K'. With H = e0:
    # A = (I - K H) P has rows P[i, :] - k_i P[0, :], and
    # (A (I - K H)')[i, j] = A[i, j] - A[i, 0] k_j
    k = (k0, k1, k2, k3)
    for i in range(NX):
        for j in range(NX):
            tmp[i, j] = P[i, j] - k[i] * P[0, j]
    for i in range(NX):
        ti0 = tmp[i, 0]
        for j in range(i, NX):
            pij = tmp[i, j] - ti0 * k[j] + k[i] * Rk * k[j]
            P[i, j] = pij
            P[j, i] = pij
    return y


@njit(cache=True)
def run_filter(Fm, Bm, Qm, r, d, x, P, current, position, out, innovation):
    """Filter a logged sequence: for each k, predict with ``current[k-1]``, update with
    ``position[k]`` (both scaled); posterior states into ``out[k]``.

    ``current[-1]`` for the first step is taken as 0 (at rest before the log starts) —
    the caller supplies the shifted input.
    """
    tmp = P.copy()
    for k in range(position.size):
        innovation[k] = kf_step(Fm, Bm, Qm, r, d, x, P, current[k], position[k], tmp)
        for i in range(NX):
            out[k, i] = x[i]
