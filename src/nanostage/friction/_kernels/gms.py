"""Kernel of the generalized Maxwell-slip model (Lampaert et al. 2003, Al-Bender et al. 2005).

Packed parameters: ``[N, Fc, Fs, vs, delta, C, sigma2, k_1..k_N, alpha_1..alpha_N,
d_1..d_N, alpha_1/k_1..alpha_N/k_N]`` (``C`` may be ``+inf``; the last block saves a
division per element and step); state ``[z_1..z_N, mode_1..mode_N, r_1..r_N]`` with
``mode_i = 0`` for a sticking element and ``+1``/``-1`` for an element slipping in that
direction, and ``r_i = dz_i/dt`` at the end of the last step (0 at rest).

The step is two loops: the element updates, written without branches or a carried
value so that LLVM vectorises them (4 elements per AVX2 instruction), then the force
summed in element order, which is the order the one-loop kernel summed in (a
vectorised float sum would reassociate it and change the result's last bits).
"""

from __future__ import annotations

import math

from numba import njit

from .common import sgn, stribeck_g

N, FC, FS, VS, DELTA, C, SIGMA2 = range(7)
HEADER = 7


@njit(cache=True, inline="always")
def step_gms(p, s, v, dt):
    """Advance every element over ``dt`` at held ``v``; return ``F`` (N).

    Element ``i`` (stiffness ``k``, fraction ``alpha``, limit ``L = alpha g(v) / k`` with
    ``g`` the Stribeck curve) follows, with ``v`` held, the exact solution of

    - sticking (``mode = 0``): ``dz/dt = v`` until ``sgn(v) z`` reaches ``L``; there it
      slips in steady state (``dz/dt = 0``), so ``z`` is clamped at ``sgn(v) L``. A
      sticking element already at or beyond ``sgn(v) L`` when the step starts (``g``
      fell with a velocity jump) slips from the start of the step;
    - slipping (``mode = sgn(v)``): ``dF_i/dt = C (alpha sgn(v) - F_i / g(v))`` with
      ``F_i = k z``, i.e. ``z`` relaxes exponentially toward ``sgn(v) L`` at the rate
      ``C / g(v)``; frozen at ``v = 0``; a velocity reversal (``sgn(v) = -mode``) makes
      it stick again.

    ``|k z|`` never exceeds ``alpha Fs``, for any ``dt`` and stiffness. Output:
    ``F = sum_i (k_i z_i + d_i dz_i/dt) + sigma2 v`` with ``dz_i/dt`` at the end of the
    step.
    """
    n = int(p[N])
    g = stribeck_g(v, p[FC], p[FS], p[VS], p[DELTA])
    sv = sgn(v)
    moving = sv != 0.0
    rate = p[C] / g
    # fraction of a slipping element's distance to its target left after the step;
    # 0 for C = inf (slipping elements sit on their target)
    decay = math.exp(-rate * dt)
    dz = v * dt
    # offsets of k_i, d_i, alpha_i / k_i in p and of mode_i, r_i in s: indexed straight
    # into p and s (no array view per step)
    kd = HEADER + 2 * n
    ka = HEADER + 3 * n
    # every case is computed and the right one selected; each condition is tested in
    # one selection (of a tuple), which keeps the loop free of branches: a condition
    # tested twice lets LLVM thread it and duplicate the stores into its branches
    for i in range(n):
        limit = p[ka + i] * g
        zi = s[i]
        mi = s[n + i]
        # slipping: z - target = (z0 - target) exp(-C t / g), dz/dt = -(C / g)(z - target)
        target = sv * limit
        gap = (zi - target) * decay
        z_slip = target + gap
        zd_slip = -rate * gap if gap != 0.0 else 0.0
        # sticking, or slipping against the motion (a reversal: sticks again)
        stick = (mi == 0.0) | (mi == -sv)
        z_free = zi + dz
        # reaches alpha g(v) within the step on the side v pushes: slips from then on;
        # already beyond it at the start (g fell with a velocity jump): slips from z.
        # beyond implies reach (sv dz >= 0 and rounding is monotonic): mode sv for both
        reach = moving & (sv * z_free >= limit)
        beyond = moving & (sv * zi >= limit)
        stuck = (
            (z_slip, zd_slip, sv) if beyond else ((target, 0.0, sv) if reach else (z_free, v, 0.0))
        )
        # a slipping element at v = 0 is frozen
        slip = (z_slip, zd_slip) if moving else (zi, 0.0)
        z_new, zdot, m_new = stuck if stick else (slip[0], slip[1], mi)
        s[i] = z_new
        s[n + i] = m_new
        s[2 * n + i] = zdot
    force = p[SIGMA2] * v
    for i in range(n):
        force += p[HEADER + i] * s[i] + p[kd + i] * s[2 * n + i]
    return force
