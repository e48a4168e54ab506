"""Compiled friction kernels: one step per model, one dispatch, the loops that use them.

Every model kernel advances its state vector ``s`` in place over one step of length
``dt`` with the slider velocity ``v`` held constant, and returns the friction force at
the end of the step. The dispatch on the model code is the single entry the closed
loop and the offline responses share.
"""

from __future__ import annotations

import math

from numba import njit

from .dahl import step_dahl
from .elastoplastic import step_elastoplastic
from .gms import step_gms
from .lugre import step_lugre
from .static import step_static

STATIC, DAHL, LUGRE, ELASTOPLASTIC, GMS = range(5)
CODES = (STATIC, DAHL, LUGRE, ELASTOPLASTIC, GMS)


@njit(cache=True, inline="always")
def step(code, p, s, v, f_hold, dt):
    """Friction force (N) after one step of ``dt`` at held velocity ``v`` (model ``code``).

    ``f_hold`` is the friction force that would bring the slider to rest at the end of
    the step, used by the static models' stick logic; NaN for a prescribed velocity.
    An unknown code gives NaN (the public wrappers refuse such a code before a run).
    """
    if code == STATIC:
        return step_static(p, s, v, f_hold, dt)
    if code == LUGRE:
        return step_lugre(p, s, v, dt)
    if code == DAHL:
        return step_dahl(p, s, v, dt)
    if code == ELASTOPLASTIC:
        return step_elastoplastic(p, s, v, dt)
    if code == GMS:
        return step_gms(p, s, v, dt)
    return math.nan


# no reference counting (numba's private ``_nrt`` option, as the closed loop in
# sim/_loop.py): the loops allocate nothing, and with counting every inlined model step
# costs atomic increments and decrements of its arrays, more than a Coulomb step itself
@njit(cache=True, _nrt=False)
def response_loop(code, p, s, velocity, dt, out):
    """Friction for a prescribed velocity: ``velocity[k]`` held over step ``k``.

    ``out[k]`` is the force at the end of step ``k`` (time ``(k + 1) dt``).
    """
    nan = float("nan")
    for k in range(velocity.size):
        out[k] = step(code, p, s, velocity[k], nan, dt)


@njit(cache=True, _nrt=False)
def mass_loop(code, p, s, mass, dt, force, stiffness, anchor, x_out, v_out, f_out):
    """A free mass on the friction model, driven by ``force`` and a spring to ``anchor``.

    Applied force on step ``k``: ``u = force[k] + stiffness (anchor[k] - x)``.
    Semi-implicit Euler: friction over the step at the held velocity, then
    ``v += dt (u - F) / m`` and ``x += dt v``. Outputs are the values at the end of
    step ``k``.
    """
    x = 0.0
    v = 0.0
    for k in range(force.size):
        u = force[k] + stiffness * (anchor[k] - x)
        # friction that would stop the slider in this step: v + dt (u - F)/m = 0
        f_hold = u + mass * v / dt
        f = step(code, p, s, v, f_hold, dt)
        # v + dt (u - F)/m, written as dt (f_hold - F)/m so that a sticking step
        # (F = f_hold) ends at exactly v = 0 instead of a rounding residue that never decays
        v = dt * (f_hold - f) / mass
        x = x + dt * v
        x_out[k] = x
        v_out[k] = v
        f_out[k] = f
