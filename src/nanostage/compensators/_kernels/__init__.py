"""Compiled compensator kernels: one step per kind, one dispatch on the kind's code.

Every kernel advances its state ``s`` in place by one control period from the command
``u`` applied over the previous period (A) and the latest position sample ``y`` (m),
writes the friction estimate and the innovation into ``out`` (``OUT_*`` columns) and
returns the feedforward current ``F_hat / k_A`` (A), ``k_A`` the compensator's own
nominal force constant. An unknown code returns NaN (the loop then stops as diverged;
the public wrappers refuse such a code before any run).
"""

from __future__ import annotations

import math

from numba import njit

from .kalman import kalman_step

NONE, KALMAN = range(2)
CODES = (NONE, KALMAN)
# columns of ``out``
OUT_FHAT, OUT_INNOV = range(2)
N_OUT = 2


@njit(cache=True, inline="always")
def step(code, p, s, u, y, out):
    """Feedforward current (A) of compensator ``code`` after one control period."""
    if code == KALMAN:
        return kalman_step(p, s, u, y, out)
    if code == NONE:
        out[OUT_FHAT] = 0.0
        out[OUT_INNOV] = 0.0
        return 0.0
    return math.nan
