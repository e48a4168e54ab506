"""Compiled kernels of the identification: the LuGre response by its state terms.

:func:`lugre_states` runs the state part of the simulator's LuGre step
(:func:`nanostage.friction._kernels.lugre.bristle_step`, which ``step_lugre`` calls) over
a prescribed velocity from rest and keeps, for every step, the bristle deflection ``z``
and its rate ``dz/dt`` at the end of the step instead of the force.
Neither depends on ``sigma1`` or ``sigma2``; the force the step returns is
``F = sigma0 z + sigma1 dz/dt + sigma2 v``, evaluated left to right, so the same
expression on these arrays gives, bit for bit, what :func:`nanostage.friction.response`
gives for any ``sigma1`` and ``sigma2``: the finite-difference columns of a LuGre fit in
those two parameters need no simulation (:mod:`nanostage.identify.dynamic_fits`).
"""

from __future__ import annotations

from numba import njit

from ..friction._kernels.lugre import bristle_step


@njit(cache=True)
def lugre_states(p, velocity, dt, z_out, zdot_out):
    """Bristle deflection and its rate at the end of each step, from ``z = 0``.

    ``p`` is the packed LuGre ``[sigma0, sigma1, sigma2, Fc, Fs, vs, delta]`` (only
    ``sigma0`` and the Stribeck curve are read); ``velocity[k]`` is held over step ``k``.
    """
    z = 0.0
    for k in range(velocity.size):
        z, zdot = bristle_step(p, z, velocity[k], dt)
        z_out[k] = z
        zdot_out[k] = zdot
