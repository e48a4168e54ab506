"""Kernel of the LuGre model (Canudas de Wit et al. 1995).

Packed parameters: ``[sigma0, sigma1, sigma2, Fc, Fs, vs, delta]``; state ``[z]``.
"""

from __future__ import annotations

import math

from numba import njit

from .common import sgn, stribeck_g

SIGMA0, SIGMA1, SIGMA2, FC, FS, VS, DELTA = range(7)
N_PARAMS = 7
Z = 0


@njit(cache=True, inline="always")
def step_lugre(p, s, v, dt):
    """Advance the bristle deflection over ``dt`` at held ``v``; return ``F`` (N).

    ``dz/dt = v - sigma0 |v| z / g(v)`` is linear in ``z`` while ``v`` is held, so it is
    solved exactly: ``z(dt) = z_ss + (z - z_ss) exp(-a dt)`` with
    ``a = sigma0 |v| / g(v)`` and ``z_ss = sgn(v) g(v) / sigma0``. Stable for any
    ``dt`` and ``sigma0``; ``|z|`` never exceeds ``max(|z0|, g(v)/sigma0)``.
    Output: ``F = sigma0 z + sigma1 dz/dt + sigma2 v`` at the end of the step.
    """
    z, zdot = bristle_step(p, s[Z], v, dt)
    s[Z] = z
    return p[SIGMA0] * z + p[SIGMA1] * zdot + p[SIGMA2] * v


@njit(cache=True, inline="always")
def bristle_step(p, z, v, dt):
    """The bristle deflection ``z`` after ``dt`` at held ``v``, and its rate ``dz/dt`` then
    (the state part of :func:`step_lugre`: it reads only ``sigma0`` and the Stribeck curve).
    """
    sigma0 = p[SIGMA0]
    g = stribeck_g(v, p[FC], p[FS], p[VS], p[DELTA])
    a = sigma0 * abs(v) / g
    z_ss = sgn(v) * g / sigma0
    # z <- z + (z_ss - z)(1 - exp(-a dt)), expm1 keeps it exact for small a dt
    z = z - (z_ss - z) * math.expm1(-a * dt)
    # dz/dt = v - sigma0 |v| z / g(v)
    return z, v - a * z
