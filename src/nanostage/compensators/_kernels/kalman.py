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
scaled estimate, its covariance and the schedule's state).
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
S_X, S_P, S_R = 0, 4, 20


@njit(cache=True, error_model="numpy")
def ieee_div(a, b):
    """``a / b`` as IEEE 754 divides (and C): inf or NaN for ``b = 0``, no exception.

    The same quotient as ``/``, bit for bit; only numba's zero-division check is left
    out. That check's raise path keeps the reference counting of the arrays of a loop
    that inlines this kernel (an atomic increment and decrement per array and step): most
    of what the written-out step saved (docs/observer.md, "Speed").
    Inside the loop a zero divisor (impossible with validated parameters) gives a
    non-finite estimate, which the loop reports as a diverged run.
    """
    return a / b


@njit(cache=True, inline="always")
def variance_law(r, r0, rs, s0, v_pred, v_ref, innov, hph):
    """Measurement variance ``R_k`` of this step from the schedule at ``r[r0:]`` (its state
    at ``rs[s0:]``, updated in place), the predicted and reference velocities (SI), the
    innovation and the predicted measurement variance ``H P- H'`` (scaled)."""
    kind = r[r0 + R_KIND]
    if kind == VELOCITY_SCALED or kind == REFERENCE_SCALED:
        speed = abs(v_pred) if kind == VELOCITY_SCALED else abs(v_ref)
        factor = 1.0 + ieee_div(speed, r[r0 + R_VREF]) ** r[r0 + R_EXP]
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
        rs[s0 + RS_R] = min(max(ieee_div(rs[s0 + RS_SUM], n), r[r0 + R_FLOOR]), ceiling)
        return rs[s0 + RS_R]
    if kind == SAGE_HUSA:
        b = r[r0 + R_FORGET]
        k = rs[s0 + RS_COUNT] + 1.0
        rs[s0 + RS_COUNT] = k
        # d_k = (1 - b) / (1 - b^(k+1))
        dk = ieee_div(1.0 - b, 1.0 - b ** (k + 1.0))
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

    The arithmetic of :func:`kf_step`, operation for operation and in its order (the
    results are the same to the bit), written out on scalars: ``F``'s ten entries on and
    above the diagonal, ``B``, ``Q``'s upper triangle, ``x`` and ``P`` are loaded from
    ``p`` and ``s`` once, every intermediate is a local, and ``x``, ``P`` are stored back
    once (no work array, no reload after a store: numba cannot tell that ``p`` and ``s``
    do not overlap). Only the entries of ``F P`` that ``F P F'``'s upper triangle reads
    are formed, and of the Joseph form's ``(I - K H) P`` only its upper triangle and
    first column. Writes ``out[0] = F_hat`` (N), ``out[1]`` the innovation (m) and
    ``out[2]`` its NIS ``nu^2 / S``; ``v_ref`` (m/s) feeds the reference-scaled R law.
    Returns the feedforward current ``F_hat / k_A`` with the filter's own nominal ``k_A``.
    """
    z = ieee_div(y, p[P_D])
    f00, f01, f02, f03 = p[P_F], p[P_F + 1], p[P_F + 2], p[P_F + 3]
    f11, f12, f13 = p[P_F + 5], p[P_F + 6], p[P_F + 7]
    f22, f23, f33 = p[P_F + 10], p[P_F + 11], p[P_F + 15]
    x0, x1, x2, x3 = s[S_X], s[S_X + 1], s[S_X + 2], s[S_X + 3]
    # P as stored (kf_step's F P reads the lower triangle too; it is P's mirror)
    a00, a01, a02, a03 = s[S_P], s[S_P + 1], s[S_P + 2], s[S_P + 3]
    a10, a11, a12, a13 = s[S_P + 4], s[S_P + 5], s[S_P + 6], s[S_P + 7]
    a20, a21, a22, a23 = s[S_P + 8], s[S_P + 9], s[S_P + 10], s[S_P + 11]
    a30, a31, a32, a33 = s[S_P + 12], s[S_P + 13], s[S_P + 14], s[S_P + 15]
    # predict: x = F x + B u
    x0 = p[P_B] * u + f00 * x0 + f01 * x1 + f02 * x2 + f03 * x3
    x1 = p[P_B + 1] * u + f11 * x1 + f12 * x2 + f13 * x3
    x2 = p[P_B + 2] * u + f22 * x2 + f23 * x3
    x3 = p[P_B + 3] * u + f33 * x3
    # P = F P F' + Q: T = F P (the entries T_ik, k >= i, that the upper triangle of
    # T F' reads), then P_ij = Q_ij + sum_{k >= j} T_ik F_jk
    t00 = 0.0 + f00 * a00 + f01 * a10 + f02 * a20 + f03 * a30
    t01 = 0.0 + f00 * a01 + f01 * a11 + f02 * a21 + f03 * a31
    t02 = 0.0 + f00 * a02 + f01 * a12 + f02 * a22 + f03 * a32
    t03 = 0.0 + f00 * a03 + f01 * a13 + f02 * a23 + f03 * a33
    t11 = 0.0 + f11 * a11 + f12 * a21 + f13 * a31
    t12 = 0.0 + f11 * a12 + f12 * a22 + f13 * a32
    t13 = 0.0 + f11 * a13 + f12 * a23 + f13 * a33
    t22 = 0.0 + f22 * a22 + f23 * a32
    t23 = 0.0 + f22 * a23 + f23 * a33
    t33 = 0.0 + f33 * a33
    p00 = p[P_Q] + t00 * f00 + t01 * f01 + t02 * f02 + t03 * f03
    p01 = p[P_Q + 1] + t01 * f11 + t02 * f12 + t03 * f13
    p02 = p[P_Q + 2] + t02 * f22 + t03 * f23
    p03 = p[P_Q + 3] + t03 * f33
    p11 = p[P_Q + 5] + t11 * f11 + t12 * f12 + t13 * f13
    p12 = p[P_Q + 6] + t12 * f22 + t13 * f23
    p13 = p[P_Q + 7] + t13 * f33
    p22 = p[P_Q + 10] + t22 * f22 + t23 * f23
    p23 = p[P_Q + 11] + t23 * f33
    p33 = p[P_Q + 15] + t33 * f33
    # innovation nu = z - H x, S = H P H' + R, K = P H' / S
    innov = z - x0
    Rk = variance_law(p, P_R, s, S_R, x1 * p[P_D + V], v_ref, innov, p00)
    S = p00 + Rk
    k0 = ieee_div(p00, S)
    k1 = ieee_div(p01, S)
    k2 = ieee_div(p02, S)
    k3 = ieee_div(p03, S)
    x0 += k0 * innov
    x1 += k1 * innov
    x2 += k2 * innov
    x3 += k3 * innov
    # Joseph form, as in kf_step: A = (I - K H) P, A_ij = P_ij - k_i P_0j (upper triangle
    # and first column), then P_ij = A_ij - A_i0 k_j + k_i R k_j
    a00 = p00 - k0 * p00
    a01 = p01 - k0 * p01
    a02 = p02 - k0 * p02
    a03 = p03 - k0 * p03
    a10 = p01 - k1 * p00
    a11 = p11 - k1 * p01
    a12 = p12 - k1 * p02
    a13 = p13 - k1 * p03
    a20 = p02 - k2 * p00
    a22 = p22 - k2 * p02
    a23 = p23 - k2 * p03
    a30 = p03 - k3 * p00
    a33 = p33 - k3 * p03
    p00 = a00 - a00 * k0 + k0 * Rk * k0
    p01 = a01 - a00 * k1 + k0 * Rk * k1
    p02 = a02 - a00 * k2 + k0 * Rk * k2
    p03 = a03 - a00 * k3 + k0 * Rk * k3
    p11 = a11 - a10 * k1 + k1 * Rk * k1
    p12 = a12 - a10 * k2 + k1 * Rk * k2
    p13 = a13 - a10 * k3 + k1 * Rk * k3
    p22 = a22 - a20 * k2 + k2 * Rk * k2
    p23 = a23 - a20 * k3 + k2 * Rk * k3
    p33 = a33 - a30 * k3 + k3 * Rk * k3
    s[S_X] = x0
    s[S_X + 1] = x1
    s[S_X + 2] = x2
    s[S_X + 3] = x3
    s[S_P] = p00
    s[S_P + 1] = p01
    s[S_P + 2] = p02
    s[S_P + 3] = p03
    s[S_P + 4] = p01
    s[S_P + 5] = p11
    s[S_P + 6] = p12
    s[S_P + 7] = p13
    s[S_P + 8] = p02
    s[S_P + 9] = p12
    s[S_P + 10] = p22
    s[S_P + 11] = p23
    s[S_P + 12] = p03
    s[S_P + 13] = p13
    s[S_P + 14] = p23
    s[S_P + 15] = p33
    f_hat = x2 * p[P_D + FR]
    out[0] = f_hat
    out[1] = innov * p[P_D]
    out[2] = ieee_div(innov * innov, S)
    return ieee_div(f_hat, p[P_KA])
