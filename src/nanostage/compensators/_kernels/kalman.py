"""Compiled Kalman-filter step of the friction observer (4 states, scalar measurement).

The filter runs in scaled coordinates ``x_s = x / d`` (``d = sqrt(diag(Q))`` per state,
chosen by the public wrapper): the Kalman filter is invariant under this similarity
transform, and the scaling keeps float64 far from its range limits where SI covariances
span 1e-18 m^2 to 1e17 N^2. It does not equalise the covariances (their conditioning is
what the Joseph form is for). Measurement ``H = [1, 0, 0, 0]`` in scaled units.

Packed R schedule ``r = [kind, R, v_ref, exponent, max_factor, window, forgetting,
floor]`` (R and floor in scaled units) with a state array ``rs`` of its own (``RS_*``
offsets; only the laws that learn from the innovations use it):

- ``kind = 0`` constant;
- ``kind = 1`` velocity-scaled on the estimate,
  ``R_k = R min(1 + (|v_pred| / v_ref)**exponent, max_factor)``, ``v_pred`` the predicted
  velocity in SI (``x_pred[1] * d[1]``);
- ``kind = 2`` velocity-scaled on the reference speed (the same law on ``|v_ref,k|``, a
  deterministic schedule);
- ``kind = 3`` covariance matching over a sliding window of ``N = window`` innovations
  (Mehra 1972): ``R_k = clip(mean_{j in window}(nu_j^2 - H P-_j H'), floor,
  max_factor R)``, the prior ``R`` until the window is full;
- ``kind = 4`` Sage-Husa with forgetting factor ``b``:
  ``R_k = clip((1 - d_k) R_{k-1} + d_k (nu_k^2 - H P-_k H'), floor, max_factor R)``,
  ``d_k = (1 - b) / (1 - b**(k+1))``, ``R_0 = R``.

Both adaptive laws include the current innovation before the gain is formed (as
Sage-Husa's recursion is written). The normalised innovation squared
``NIS_k = nu_k^2 / (H P-_k H' + R_k)`` is returned beside the innovation.

As a compensator of the closed loop (:func:`kalman_step`) the filter takes one flat
parameter array ``p`` (``P_*`` offsets: ``F``, ``B``, ``Q`` scaled, the scaling ``d``, the
nominal ``k_A`` and the R schedule) and one flat state array ``s`` (``S_*`` offsets: the
scaled estimate, its covariance, a work array and the schedule's state).
"""

from __future__ import annotations

from numba import njit

NX = 4
X, V, FR, DF = range(4)
R_KIND, R_BASE, R_VREF, R_EXP, R_MAX, R_WINDOW, R_FORGET, R_FLOOR = range(8)
CONSTANT, VELOCITY_SCALED, REFERENCE_SCALED, COVARIANCE_MATCHING, SAGE_HUSA = range(5)
N_SCHEDULE = 8
# schedule state: the current estimate, samples seen, ring head, window sum, the window
RS_R, RS_COUNT, RS_HEAD, RS_SUM, RS_BUF = range(5)
# flat compensator layout: parameters ...
P_F, P_B, P_Q, P_D, P_KA, P_R = 0, 16, 20, 36, 40, 41
N_PARAMS = P_R + N_SCHEDULE
# ... and state (the schedule's state from S_R to the end)
S_X, S_P, S_TMP, S_R = 0, 4, 20, 36


@njit(cache=True, inline="always")
def variance_law(r, r0, rs, s0, v_pred, v_ref, innov, hph):
    """Measurement variance ``R_k`` of this step from the schedule at ``r[r0:]`` (its state
    at ``rs[s0:]``, updated in place), the predicted and reference velocities (SI), the
    innovation and the predicted measurement variance ``H P- H'`` (scaled)."""
    kind = r[r0 + R_KIND]
    if kind == VELOCITY_SCALED or kind == REFERENCE_SCALED:
        speed = abs(v_pred) if kind == VELOCITY_SCALED else abs(v_ref)
        factor = 1.0 + (speed / r[r0 + R_VREF]) ** r[r0 + R_EXP]
        return r[r0 + R_BASE] * min(factor, r[r0 + R_MAX])
    if kind == COVARIANCE_MATCHING:
        n = int(r[r0 + R_WINDOW])
        val = innov * innov - hph
        count = int(rs[s0 + RS_COUNT])
        if count < n:
            rs[s0 + RS_BUF + count] = val
            rs[s0 + RS_SUM] += val
            rs[s0 + RS_COUNT] = count + 1
        else:
            head = int(rs[s0 + RS_HEAD])
            rs[s0 + RS_SUM] += val - rs[s0 + RS_BUF + head]
            rs[s0 + RS_BUF + head] = val
            head = head + 1 if head + 1 < n else 0
            rs[s0 + RS_HEAD] = head
            if head == 0:
                # once per window the running sum is recomputed: its rounding never drifts
                acc = 0.0
                for j in range(n):
                    acc += rs[s0 + RS_BUF + j]
                rs[s0 + RS_SUM] = acc
        if rs[s0 + RS_COUNT] < n:
            return r[r0 + R_BASE]
        ceiling = r[r0 + R_BASE] * r[r0 + R_MAX]
        rs[s0 + RS_R] = min(max(rs[s0 + RS_SUM] / n, r[r0 + R_FLOOR]), ceiling)
        return rs[s0 + RS_R]
    if kind == SAGE_HUSA:
        b = r[r0 + R_FORGET]
        k = rs[s0 + RS_COUNT] + 1.0
        rs[s0 + RS_COUNT] = k
        # d_k = (1 - b) / (1 - b^(k+1))
        dk = (1.0 - b) / (1.0 - b ** (k + 1.0))
        prev = rs[s0 + RS_R] if k > 1.0 else r[r0 + R_BASE]
        est = (1.0 - dk) * prev + dk * (innov * innov - hph)
        rs[s0 + RS_R] = min(max(est, r[r0 + R_FLOOR]), r[r0 + R_BASE] * r[r0 + R_MAX])
        return rs[s0 + RS_R]
    return r[r0 + R_BASE]


@njit(cache=True)
def measurement_variance(r, rs, v_pred):
    """Measurement variance of a memoryless schedule (kinds 0 to 2, no reference speed)
    at the predicted velocity ``v_pred`` (m/s)."""
    return variance_law(r, 0, rs, 0, v_pred, 0.0, 0.0, 0.0)


@njit(cache=True)
def kf_step(Fm, Bm, Qm, r, rs, d, x, P, u, z, tmp, v_ref=0.0):
    """One predict(u) + update(z) of the scaled filter, in place on ``x`` and ``P``.

    ``F`` is upper triangular (the ZOH transition of a chain of integrators), which the
    products below use: entries below the diagonal are never read. ``P`` is kept exactly
    symmetric by computing its upper triangle and mirroring it. ``tmp`` is a 4x4 work
    array; ``v_ref`` the reference velocity (m/s) of the reference-scaled law. Returns the
    innovation ``z - H x_pred`` (scaled).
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
    # innovation y = z - H x, S = H P H' + R, K = P H' / S
    y = z - x[0]
    Rk = variance_law(r, 0, rs, 0, x[V] * d[V], v_ref, y, P[0, 0])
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
def run_filter(Fm, Bm, Qm, r, rs, d, x, P, current, position, out, innovation):
    """Filter a logged sequence: for each k, predict with ``current[k-1]``, update with
    ``position[k]`` (both scaled); posterior states into ``out[k]``.

    ``current[-1]`` for the first step is taken as 0 (at rest before the log starts) —
    the caller supplies the shifted input.
    """
    tmp = P.copy()
    for k in range(position.size):
        innovation[k] = kf_step(Fm, Bm, Qm, r, rs, d, x, P, current[k], position[k], tmp)
        for i in range(NX):
            out[k, i] = x[i]


@njit(cache=True, inline="always")
def kalman_step(p, s, u, y, v_ref, out):
    """The filter as a compensator: predict(``u``), update(``y``, m) on the flat layout.

    The arithmetic of :func:`kf_step`, operation for operation (the results are the same
    to the bit), indexed straight into ``p`` and ``s``: no array view is made per step.
    Writes ``out[0] = F_hat`` (N), ``out[1]`` the innovation (m) and ``out[2]`` its NIS
    ``nu^2 / S``; ``v_ref`` (m/s) feeds the reference-scaled R law. Returns the
    feedforward current ``F_hat / k_A`` with the filter's own nominal ``k_A``.
    """
    z = y / p[P_D]
    # predict: x = F x + B u
    for i in range(NX):
        acc = p[P_B + i] * u
        for j in range(i, NX):
            acc += p[P_F + NX * i + j] * s[S_X + j]
        s[S_X + i] = acc
    # P = F P F' + Q: tmp = F P, then the upper triangle of tmp F'
    for i in range(NX):
        for j in range(NX):
            acc = 0.0
            for k in range(i, NX):
                acc += p[P_F + NX * i + k] * s[S_P + NX * k + j]
            s[S_TMP + NX * i + j] = acc
    for i in range(NX):
        for j in range(i, NX):
            acc = p[P_Q + NX * i + j]
            for k in range(j, NX):
                acc += s[S_TMP + NX * i + k] * p[P_F + NX * j + k]
            s[S_P + NX * i + j] = acc
            s[S_P + NX * j + i] = acc
    # innovation y = z - H x, S = H P H' + R, K = P H' / S
    innov = z - s[S_X]
    Rk = variance_law(p, P_R, s, S_R, s[S_X + V] * p[P_D + V], v_ref, innov, s[S_P])
    S = s[S_P] + Rk
    k0 = s[S_P] / S
    k1 = s[S_P + NX] / S
    k2 = s[S_P + 2 * NX] / S
    k3 = s[S_P + 3 * NX] / S
    s[S_X] += k0 * innov
    s[S_X + 1] += k1 * innov
    s[S_X + 2] += k2 * innov
    s[S_X + 3] += k3 * innov
    # Joseph form, as in kf_step
    k = (k0, k1, k2, k3)
    for i in range(NX):
        for j in range(NX):
            s[S_TMP + NX * i + j] = s[S_P + NX * i + j] - k[i] * s[S_P + j]
    for i in range(NX):
        ti0 = s[S_TMP + NX * i]
        for j in range(i, NX):
            pij = s[S_TMP + NX * i + j] - ti0 * k[j] + k[i] * Rk * k[j]
            s[S_P + NX * i + j] = pij
            s[S_P + NX * j + i] = pij
    f_hat = s[S_X + FR] * p[P_D + FR]
    out[0] = f_hat
    out[1] = innov * p[P_D]
    out[2] = innov * innov / S
    return f_hat / p[P_KA]
