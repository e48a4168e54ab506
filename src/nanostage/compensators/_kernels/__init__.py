"""Compiled compensator kernels: one step per kind, one dispatch on the kind's code.

Every kernel advances its state ``s`` in place by one control period from the command
``u`` applied over the previous period (A), the latest position sample ``y`` (m) and the
reference's velocity ``v_ref`` (m/s) and acceleration ``a_ref`` (m/s^2) at this control
instant (exact, from the trajectory's closed form; only the feedforward and the
reference-scaled R law read them), writes the friction estimate, the innovation and the
normalised innovation squared into ``out`` (``OUT_*`` columns; NIS is 0 for the
compensators without an innovation covariance) and returns the feedforward current
(A): ``F_hat / k_A``, ``k_A`` the compensator's own nominal force constant, plus any
inertia feedforward. An unknown code returns NaN (the loop then stops as diverged; the
public wrappers refuse such a code before any run).
"""

from __future__ import annotations

import math

from numba import njit

from .feedforward import feedforward_step
from .kalman import kalman_step
from .linear import linear_step

NONE, KALMAN, DOB, ESO, FEEDFORWARD = range(5)
CODES = (NONE, KALMAN, DOB, ESO, FEEDFORWARD)
# columns of ``out``
OUT_FHAT, OUT_INNOV, OUT_NIS = range(3)
N_OUT = 3


@njit(cache=True, inline="always")
def step(code, p, s, u, y, v_ref, a_ref, out):
    """Feedforward current (A) of compensator ``code`` after one control period."""
    if code == KALMAN:
        return kalman_step(p, s, u, y, v_ref, out)
    if code == DOB or code == ESO:
        return linear_step(p, s, u, y, out)
    if code == FEEDFORWARD:
        return feedforward_step(p, s, u, y, v_ref, a_ref, out)
    if code == NONE:
        out[OUT_FHAT] = 0.0
        out[OUT_INNOV] = 0.0
        out[OUT_NIS] = 0.0
        return 0.0
    return math.nan
