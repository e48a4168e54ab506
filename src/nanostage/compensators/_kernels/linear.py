"""Compiled step of a linear compensator in one state-space form (the disturbance
observer and the extended-state observer).

``o_k = A o_{k-1} + b_u u_{k-1} + b_y (y_k - y_0)``, ``F_hat_k = c o_k``, the friction
estimate (N), and the innovation ``y_k - y_0 - (h o_{k-1} + h_u u_{k-1})`` (the
observer's one-step prediction of the sample; 0 where it has none). Positions
enter relative to the run's first sample ``y_0`` (kept in the state), so a slider at rest
gives an estimate of exactly zero.

Flat parameters (``P_*`` offsets): ``[n, k_A, h_u, has_prediction, A (n x n), b_u (n),
b_y (n), c (n), h (n)]``; state ``[y_0, o (n), work (n)]``.
"""

from __future__ import annotations

from numba import njit

P_N, P_KA, P_HU, P_PRED, P_A = range(5)
S_Y0, S_O = 0, 1


def layout(n: int) -> tuple[int, int, int, int, int]:
    """Offsets of ``b_u, b_y, c, h`` and the parameter count for ``n`` states."""
    bu = P_A + n * n
    return bu, bu + n, bu + 2 * n, bu + 3 * n, bu + 4 * n


@njit(cache=True, inline="always")
def linear_step(p, s, u, y, out):
    """One period of the linear observer; returns the feedforward ``F_hat / k_A`` (A)."""
    n = int(p[P_N])
    bu = P_A + n * n
    by = bu + n
    c = by + n
    h = c + n
    w = S_O + n
    z = y - s[S_Y0]
    # innovation against the one-step prediction h o_{k-1} + h_u u_{k-1}
    pred = p[P_HU] * u
    for i in range(n):
        pred += p[h + i] * s[S_O + i]
    # o_k = A o_{k-1} + b_u u + b_y z, into the work rows, then copied back
    for i in range(n):
        acc = p[bu + i] * u + p[by + i] * z
        for j in range(n):
            acc += p[P_A + n * i + j] * s[S_O + j]
        s[w + i] = acc
    f_hat = 0.0
    for i in range(n):
        s[S_O + i] = s[w + i]
        f_hat += p[c + i] * s[w + i]
    out[0] = f_hat
    out[1] = (z - pred) if p[P_PRED] != 0.0 else 0.0
    out[2] = 0.0
    return f_hat / p[P_KA]
