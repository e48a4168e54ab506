"""Compiled kernels of the identification: the LuGre response by its state terms.

:func:`lugre_states` runs the arithmetic of the simulator's LuGre step
(:func:`nanostage.friction._kernels.lugre.step_lugre`, the same operations in the same
order) over a prescribed velocity from rest and keeps, for every step, the bristle
deflection ``z`` and its rate ``dz/dt`` at the end of the step instead of the force.
Neither depends on ``sigma1`` or ``sigma2``; the force the step returns is
``F = sigma0 z + sigma1 dz/dt + sigma2 v``, evaluated left to right, so the same
expression on these arrays gives, bit for bit, what :func:`nanostage.friction.response`
gives for any ``sigma1`` and ``sigma2``: the finite-difference columns of a LuGre fit in
those two parameters need no simulation (:mod:`nanostage.identify.dynamic_fits`).
"""

from __future__ import annotations

import math

from numba import njit

from ..friction._kernels.common import sgn, stribeck_g
from ..friction._kernels.lugre import DELTA, FC, FS, SIGMA0, VS


@njit(cache=True)
def lugre_states(p, velocity, dt, z_out, zdot_out):
    """Bristle deflection and its rate at the end of each step, from ``z = 0``.

    ``p`` is the packed LuGre ``[sigma0, sigma1, sigma2, Fc, Fs, vs, delta]`` (only
    ``sigma0`` and the Stribeck curve are read); ``velocity[k]`` is held over step ``k``.
    """
    sigma0 = p[SIGMA0]
    z = 0.0
    for k in range(velocity.size):
        v = velocity[k]
        g = stribeck_g(v, p[FC], p[FS], p[VS], p[DELTA])
        a = sigma0 * abs(v) / g
        z_ss = sgn(v) * g / sigma0
        # z <- z + (z_ss - z)(1 - exp(-a dt)), as in step_lugre
        z = z - (z_ss - z) * math.expm1(-a * dt)
        z_out[k] = z
        # dz/dt = v - sigma0 |v| z / g(v)
        zdot_out[k] = v - a * z
