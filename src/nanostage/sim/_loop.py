"""The compiled multirate closed loop: plant and sensor at the sensor rate (with
substeps), PID and friction compensator at the control rate.

One pass per control period, data flowing one way:
sensor sample -> compensator(u_prev, z) -> PID + F_hat / k_A,nominal -> DAC -> plant.

The controller side (PID, compensator, feedforward) reads only its own packed
parameters, built from the nominal stage; the plant side (``sp``, the friction model)
reads only the simulated plant's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..compensators._kernels import N_OUT, OUT_FHAT, OUT_INNOV, OUT_NIS
from ..compensators._kernels import step as compensator_step
from ..control._kernels import pid_step
from ..friction._kernels import step as friction_step
from ..stage import (
    DELAY,
    FORCE_NOISE,
    I_LSB,
    I_MAX,
    KA,
    MASS,
    OFFSET,
    RATIO,
    RESOLUTION,
    RIPPLE_AMP,
    RIPPLE_PERIOD,
    SENSOR_DT,
    SENSOR_NOISE,
    SUBSTEPS,
)

# output columns, one row per control period
T_REF, T_X, T_Y, T_V, T_U, T_F, T_FHAT, T_INNOV, T_NIS = range(9)
N_TRACE = 9
# status codes
OK, DIVERGED, SATURATED, INTEGRATION = 0, 1, 2, 3
# the loop's state carried from one chunk to the next (``carry``, see ``loop_init``):
# plant x, v, F; the held command u; ring-buffer head; saturation run and total; status;
# consecutive growing velocity sign flips; then the delay line of delay + 1 samples
C_X, C_V, C_F, C_U, C_HEAD, C_SAT_RUN, C_SAT_TOTAL, C_STATUS, C_FLIPS = range(9)
C_BUF = 9
#: consecutive substeps whose velocity changes sign and grows that mark the plant
#: integration (not the loop) as unstable: semi-implicit Euler of a stiff friction or
#: bristle mode with ``w dt > 2`` alternates in sign and grows at every substep, while a
#: resolved motion changes sign at most once per half period of many substeps
FLIP_LIMIT = 16
#: a run that diverges (runaway or non-finite) after this many consecutive growing sign
#: flips in its last control period diverged in the plant integration too (a fast blow-up
#: overflows before FLIP_LIMIT flips)
FLIP_AT_DIVERGENCE = 3


@njit(cache=True)
def quantize(value, step):
    """``value`` rounded to a multiple of ``step`` (unchanged when ``step`` is 0)."""
    if step > 0.0:
        return step * math.floor(value / step + 0.5)
    return value


@njit(cache=True)
def closed_loop(sp, friction, pid, compensator, ref, ref_d, rng, limits, trace, carry):
    """Run the loop over ``ref`` (one reference sample per control period); ``ref_d[k]``
    is the reference velocity and acceleration at the same instant (the compensator's).

    Plant side: ``sp`` is the plant's ``Stage.pack()``, ``friction = (code, params,
    state)`` its friction model. Controller side: ``pid = (params, state, output_limit)``
    and ``compensator = (code, params, state)`` (see
    :mod:`nanostage.compensators._kernels`), both from the nominal stage. ``rng`` a
    ``numpy.random.Generator``; ``limits = (runaway, sat_limit)``.

    Noise: for each sensor sample, one standard-normal draw for the force noise (held
    over the sample), then one for the sensor noise; a source whose standard deviation
    is 0 draws nothing. Fills ``trace[k]`` (see the ``T_*`` columns) and returns
    ``(status, steps_done, saturated_steps)``. ``status`` is OK, DIVERGED (non-finite
    state or ``|ref - x| > runaway``; the run stops there) or SATURATED (the command
    stayed at the current limit for more than ``sat_limit`` consecutive periods; the run
    goes on) or INTEGRATION (the slider's velocity changed sign and grew over
    :data:`FLIP_LIMIT` consecutive substeps: the plant integration, not the loop, is
    unstable; the run stops there).

    ``carry`` (from :func:`loop_init`) holds the loop's own state and is updated in place,
    as are the friction, PID and compensator states and ``rng``: calling the kernel on
    consecutive slices of the reference continues the run exactly, bit for bit.
    """
    fcode, fp, fs = friction
    pp, ps, u_max = pid
    ccode, cp, cs = compensator
    runaway, sat_limit = limits
    m = sp[MASS]
    ka = sp[KA]
    i_max = sp[I_MAX]
    lsb = sp[I_LSB]
    res = sp[RESOLUTION]
    noise = sp[SENSOR_NOISE]
    f_noise = sp[FORCE_NOISE]
    offset = sp[OFFSET]
    ripple_a = sp[RIPPLE_AMP]
    ripple_k = 2.0 * math.pi / sp[RIPPLE_PERIOD]
    ratio = int(sp[RATIO])
    nsub = int(sp[SUBSTEPS])
    delay = int(sp[DELAY])
    dt = sp[SENSOR_DT] / nsub
    m_dt = m / dt
    dt_m = dt / m

    # ring buffer of the last delay+1 sensor samples
    buf = carry[C_BUF : C_BUF + delay + 1]
    x = carry[C_X]
    v = carry[C_V]
    f = carry[C_F]
    u = carry[C_U]
    head = int(carry[C_HEAD])
    sat_run = int(carry[C_SAT_RUN])
    sat_total = int(carry[C_SAT_TOTAL])
    status = int(carry[C_STATUS])
    flips = int(carry[C_FLIPS])
    cout = np.zeros(N_OUT)
    n = ref.size
    done = n
    for k in range(n):
        # the controller reads the sample taken delay samples ago
        oldest = head + 1 if head < delay else 0
        y = buf[oldest]
        # the compensator's feedforward F_hat / k_A, with its own nominal k_A
        u_ff = compensator_step(ccode, cp, cs, u, y, ref_d[k, 0], ref_d[k, 1], cout)
        e = ref[k] - y
        u_cmd = pid_step(pp, ps, e, u_ff, u_max)
        # DAC: quantised, within the current range
        u = min(max(quantize(u_cmd, lsb), -i_max), i_max)
        if abs(u_cmd) >= i_max:
            sat_run += 1
            sat_total += 1
            if sat_run > sat_limit and status == OK:
                status = SATURATED
        else:
            sat_run = 0
        trace[k, T_REF] = ref[k]
        trace[k, T_X] = x
        trace[k, T_Y] = y
        trace[k, T_V] = v
        trace[k, T_U] = u
        trace[k, T_F] = f
        trace[k, T_FHAT] = cout[OUT_FHAT]
        trace[k, T_INNOV] = cout[OUT_INNOV]
        trace[k, T_NIS] = cout[OUT_NIS]
        # plant over one control period
        period_flips = 0
        for _ in range(ratio):
            f_base = ka * (u + offset)
            if f_noise > 0.0:
                f_base += f_noise * rng.standard_normal()
            for _ in range(nsub):
                f_motor = f_base
                if ripple_a != 0.0:
                    f_motor += ripple_a * math.sin(ripple_k * x)
                # friction that would stop the slider in this substep: f_motor + m v / dt
                f_hold = f_motor + m_dt * v
                f = friction_step(fcode, fp, fs, v, f_hold, dt)
                # v + dt (f_motor - F) / m, written so that a sticking step ends at v = 0
                v_new = dt_m * (f_hold - f)
                # the integration's own instability: a sign flip that grows, substep after
                # substep (a resolved motion reverses at most once per many substeps)
                if v_new * v < 0.0 and abs(v_new) > abs(v):
                    flips += 1
                    period_flips = max(period_flips, flips)
                else:
                    flips = 0
                v = v_new
                x = x + dt * v
            meas = x
            if noise > 0.0:
                meas += noise * rng.standard_normal()
            head = head + 1 if head < delay else 0
            buf[head] = quantize(meas, res)
        if period_flips >= FLIP_LIMIT:
            status = INTEGRATION
            done = k + 1
            break
        if not (math.isfinite(x) and math.isfinite(v)) or abs(ref[k] - x) > runaway:
            status = INTEGRATION if period_flips >= FLIP_AT_DIVERGENCE else DIVERGED
            done = k + 1
            break
    carry[C_X] = x
    carry[C_V] = v
    carry[C_F] = f
    carry[C_U] = u
    carry[C_HEAD] = head
    carry[C_SAT_RUN] = sat_run
    carry[C_SAT_TOTAL] = sat_total
    carry[C_STATUS] = status
    carry[C_FLIPS] = flips
    return status, done, sat_total


def loop_init(sp, x0):
    """The loop's carried state at rest at ``x0`` (m) for the plant ``sp = Stage.pack()``.

    Returns ``carry``: the slider at ``x0`` with ``v = F = u = 0``, status OK and the
    delay line filled with the quantised ``x0``.
    """
    delay = int(sp[DELAY])
    carry = np.zeros(C_BUF + delay + 1)
    carry[C_X] = x0
    carry[C_BUF:] = quantize(x0, sp[RESOLUTION])
    return carry
