"""The compiled multirate closed loop: plant and sensor at the sensor rate (with
substeps), PID and friction compensator at the control rate.

One pass per control period, data flowing one way:
sensor sample -> compensator(u_prev, z) -> PID + F_hat / k_A,nominal -> DAC
-> command delay line -> plant.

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
    CMD_DELAY,
    DELAY,
    FORCE_NOISE,
    HALL_PITCH,
    HAS_MODE,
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
    ZOH,
    ZOH_CLAMPED,
)

# output columns, one row per control period
T_REF, T_X, T_Y, T_V, T_U, T_F, T_FHAT, T_INNOV, T_NIS = range(9)
N_TRACE = 9
# status codes
OK, DIVERGED, SATURATED, INTEGRATION = 0, 1, 2, 3
# the loop's state carried from one chunk to the next (``carry``, see ``loop_init``):
# body 1's x, v (the whole slider when rigid), F; the held command u; ring-buffer head;
# saturation run and total; status; consecutive growing velocity sign flips; the mode's
# deflection d = x1 - x2 and its rate (0 when rigid); the command delay line's head; then
# the sensor delay line of delay + 1 samples and the command delay line of command_delay
C_X, C_V, C_F, C_U, C_HEAD, C_SAT_RUN, C_SAT_TOTAL, C_STATUS, C_FLIPS = range(9)
C_D, C_VD, C_UHEAD = 9, 10, 11
C_BUF = 12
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
        # np.floor stays a float (math.floor makes an int64 and back: the same value
        # below 2**63, two conversions more per sample)
        return step * np.floor(value / step + 0.5)
    return value


@njit(cache=True, inline="always")
def hall_factor(theta):
    """Six-step commutation factor ``cos(theta - theta_hat)`` at electrical angle ``theta``.

    ``theta_hat = (floor(theta / 60 deg) + 1/2) 60 deg``, the centre of the Hall sector
    holding ``theta``: the factor is in ``[cos(30 deg), 1]``, periodic in 60 deg.
    """
    sector = math.pi / 3.0
    return math.cos(theta - (math.floor(theta / sector) + 0.5) * sector)


@njit(cache=True, inline="always")
def motor_force(f_cur, f_dist, f_base, hall_k, ripple_a, ripple_k, x):
    """``k_A (u + i_offset) h(x) + F_noise + A sin(2 pi x / p)`` at body 1's ``x``.

    ``f_base = f_cur + f_dist`` is used as is when the commutation is ideal, so the rigid
    default runs the arithmetic it always ran.
    """
    if hall_k != 0.0:
        f_motor = f_cur * hall_factor(hall_k * x) + f_dist
    else:
        f_motor = f_base
    if ripple_a != 0.0:
        f_motor += ripple_a * math.sin(ripple_k * x)
    return f_motor


@njit(cache=True, inline="always")
def plant_constants(sp):
    """What :func:`plant_period` derives from ``sp``, computed once per chunk."""
    nsub = int(sp[SUBSTEPS])
    dt = sp[SENSOR_DT] / nsub
    hall_k = 0.0 if sp[HALL_PITCH] == 0.0 else 2.0 * math.pi / sp[HALL_PITCH]
    return (
        dt,
        sp[MASS] / dt,
        dt / sp[MASS],
        2.0 * math.pi / sp[RIPPLE_PERIOD],
        hall_k,
        int(sp[RATIO]),
        nsub,
        sp[HAS_MODE] != 0.0,
    )


# inlined into each loop: a call per control period passed some 40 values through the
# stack and kept the loop's state out of registers
@njit(cache=True, inline="always")
def plant_period(sp, pc, friction, rng, u, x, v, d, vd, f, flips, buf, head, delay):
    """Advance the plant over one control period at the applied current ``u`` (A).

    ``x, v`` body 1's position and velocity, ``d, vd`` the mode's deflection
    ``x1 - x2`` and its rate (both stay 0 on a rigid stage), ``f`` the friction, ``flips``
    the run of growing velocity sign flips; each sensor sample goes into the ring buffer
    ``buf`` (head ``head``, ``delay + 1`` samples); ``pc`` is
    :func:`plant_constants` of ``sp``. Returns the new
    ``(x, v, d, vd, f, flips, head, period_flips)``.

    Rigid: semi-implicit Euler on ``m v' = f_motor - F`` (see docs/simulation.md). With a
    mode, the two bodies' linear part is the exact ZOH of ``Stage.pack()``'s tables with
    the force on body 1 held over the substep, and friction the model's step at body 1's
    held velocity; a substep that starts at rest and whose friction holds (``F`` equals
    the hold force) keeps body 1 exactly at rest and swings body 2 on the clamped spring.
    """
    fcode, fp, fs = friction
    dt, m_dt, dt_m, ripple_k, hall_k, ratio, nsub, has_mode = pc
    noise = sp[SENSOR_NOISE]
    f_noise = sp[FORCE_NOISE]
    res = sp[RESOLUTION]
    ripple_a = sp[RIPPLE_AMP]
    f_cur = sp[KA] * (u + sp[OFFSET])
    period_flips = 0
    # the free table: rows x1 increment, v1, d, d'; columns v1, d, d', F (stage.ZOH)
    z = ZOH
    zc = ZOH_CLAMPED
    b1 = sp[z + 7]
    for _ in range(ratio):
        f_base = f_cur
        f_dist = 0.0
        if f_noise > 0.0:
            f_dist = f_noise * rng.standard_normal()
            f_base += f_dist
        for _ in range(nsub):
            f_motor = motor_force(f_cur, f_dist, f_base, hall_k, ripple_a, ripple_k, x)
            if has_mode:
                # v1 at the end of a free substep is a1 + b1 (f_motor - F): the friction
                # that leaves body 1 at rest there, spring and damper included
                a1 = sp[z + 4] * v + sp[z + 5] * d + sp[z + 6] * vd
                f_hold = f_motor + a1 / b1
            else:
                # friction that would stop the slider in this substep: f_motor + m v / dt
                f_hold = f_motor + m_dt * v
            # one call site: the friction dispatch is inlined once
            f = friction_step(fcode, fp, fs, v, f_hold, dt)
            if not has_mode:
                # v + dt (f_motor - F) / m, written so that a sticking step ends at v = 0
                v_new = dt_m * (f_hold - f)
            elif v == 0.0 and f == f_hold:
                # stuck over the whole substep: x1 fixed, d'' = -(k d + c d') / m2
                v_new = 0.0
                d_new = sp[zc] * d + sp[zc + 1] * vd
                vd = sp[zc + 2] * d + sp[zc + 3] * vd
                d = d_new
            else:
                force = f_motor - f
                dx = sp[z] * v + sp[z + 1] * d + sp[z + 2] * vd + sp[z + 3] * force
                # a1 + b1 (f_motor - F), written so that a stopping substep ends at 0
                v_new = b1 * (f_hold - f)
                d_new = sp[z + 8] * v + sp[z + 9] * d + sp[z + 10] * vd + sp[z + 11] * force
                vd = sp[z + 12] * v + sp[z + 13] * d + sp[z + 14] * vd + sp[z + 15] * force
                d = d_new
                x = x + dx
            # the integration's own instability: a sign flip that grows, substep after
            # substep (a resolved motion reverses at most once per many substeps)
            if v_new * v < 0.0 and abs(v_new) > abs(v):
                flips += 1
                period_flips = max(period_flips, flips)
            else:
                flips = 0
            v = v_new
            if not has_mode:
                x = x + dt * v
        # the interferometer sees body 2: x2 = x1 - d (d stays 0 on a rigid stage)
        meas = x - d
        if noise > 0.0:
            meas += noise * rng.standard_normal()
        head = head + 1 if head < delay else 0
        buf[head] = quantize(meas, res)
    return x, v, d, vd, f, flips, head, period_flips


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
    return _closed_loop(
        sp, friction, pid, compensator, ref, ref_d, rng, limits, trace, carry, np.zeros(N_OUT)
    )


# Compiled without the runtime's reference counting (numba's ``_nrt`` option): the loop
# allocates nothing (``cout`` comes from closed_loop) and every array it touches is
# owned by the caller for the whole call, while with counting each array that an
# inlined kernel binds (the friction and compensator dispatches, their views) costs two
# atomic operations per call: about 40 a control period, half of a LuGre loop's time.
# (``_nrt`` is private: a numba without it raises KeyError at the first call.)
@njit(cache=True, _nrt=False)
def _closed_loop(sp, friction, pid, compensator, ref, ref_d, rng, limits, trace, carry, cout):
    """:func:`closed_loop` with the compensator's output row ``cout`` (``N_OUT``) given."""
    pp, ps, u_max = pid
    ccode, cp, cs = compensator
    runaway, sat_limit = limits
    i_max = sp[I_MAX]
    lsb = sp[I_LSB]
    delay = int(sp[DELAY])
    cmd_delay = int(sp[CMD_DELAY])
    pc = plant_constants(sp)

    # ring buffer of the last delay+1 sensor samples, then the command delay line
    buf = carry[C_BUF : C_BUF + delay + 1]
    ubuf = carry[C_BUF + delay + 1 : C_BUF + delay + 1 + cmd_delay]
    x = carry[C_X]
    v = carry[C_V]
    d = carry[C_D]
    vd = carry[C_VD]
    f = carry[C_F]
    u = carry[C_U]
    head = int(carry[C_HEAD])
    uhead = int(carry[C_UHEAD])
    sat_run = int(carry[C_SAT_RUN])
    sat_total = int(carry[C_SAT_TOTAL])
    status = int(carry[C_STATUS])
    flips = int(carry[C_FLIPS])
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
        # the sensed body: x2 = x1 - d, v2 = v1 - d' (the slider itself when rigid)
        trace[k, T_X] = x - d
        trace[k, T_Y] = y
        trace[k, T_V] = v - vd
        trace[k, T_U] = u
        trace[k, T_F] = f
        trace[k, T_FHAT] = cout[OUT_FHAT]
        trace[k, T_INNOV] = cout[OUT_INNOV]
        trace[k, T_NIS] = cout[OUT_NIS]
        # the amplifier applies the command of cmd_delay periods ago
        u_amp = u
        if cmd_delay > 0:
            u_amp = ubuf[uhead]
            ubuf[uhead] = u
            uhead = uhead + 1 if uhead + 1 < cmd_delay else 0
        x, v, d, vd, f, flips, head, period_flips = plant_period(
            sp, pc, friction, rng, u_amp, x, v, d, vd, f, flips, buf, head, delay
        )
        if period_flips >= FLIP_LIMIT:
            status = INTEGRATION
            done = k + 1
            break
        if (
            not (math.isfinite(x) and math.isfinite(v) and math.isfinite(d))
            or abs(ref[k] - (x - d)) > runaway
        ):
            status = INTEGRATION if period_flips >= FLIP_AT_DIVERGENCE else DIVERGED
            done = k + 1
            break
    carry[C_X] = x
    carry[C_V] = v
    carry[C_D] = d
    carry[C_VD] = vd
    carry[C_F] = f
    carry[C_U] = u
    carry[C_HEAD] = head
    carry[C_UHEAD] = uhead
    carry[C_SAT_RUN] = sat_run
    carry[C_SAT_TOTAL] = sat_total
    carry[C_STATUS] = status
    carry[C_FLIPS] = flips
    return status, done, sat_total


def loop_init(sp, x0):
    """The loop's carried state at rest at ``x0`` (m) for the plant ``sp = Stage.pack()``.

    Returns ``carry``: the slider at ``x0`` with ``v = F = u = 0`` (the mode at rest,
    ``d = 0``), status OK, the sensor delay line filled with the quantised ``x0`` and the
    command delay line with zeros (the amplifier was off before the run).
    """
    delay = int(sp[DELAY])
    cmd_delay = int(sp[CMD_DELAY])
    carry = np.zeros(C_BUF + delay + 1 + cmd_delay)
    carry[C_X] = x0
    carry[C_BUF : C_BUF + delay + 1] = quantize(x0, sp[RESOLUTION])
    return carry


@njit(cache=True, _nrt=False)  # allocates nothing: no reference counting (see _closed_loop)
def open_loop(sp, friction, current, rng, trace, carry):
    """The plant alone, driven by ``current[k]`` (A, the command of period ``k``).

    The same plant period, command delay line and noise draws as :func:`closed_loop`, no
    controller and no DAC: for tests and frequency responses of the plant. Fills
    ``trace[k]`` (``T_REF`` and the controller columns 0, ``T_Y`` the sample the
    controller would read) and updates ``carry`` (from :func:`loop_init`) in place.
    """
    delay = int(sp[DELAY])
    cmd_delay = int(sp[CMD_DELAY])
    pc = plant_constants(sp)
    buf = carry[C_BUF : C_BUF + delay + 1]
    ubuf = carry[C_BUF + delay + 1 : C_BUF + delay + 1 + cmd_delay]
    x = carry[C_X]
    v = carry[C_V]
    d = carry[C_D]
    vd = carry[C_VD]
    f = carry[C_F]
    head = int(carry[C_HEAD])
    uhead = int(carry[C_UHEAD])
    flips = int(carry[C_FLIPS])
    for k in range(current.size):
        oldest = head + 1 if head < delay else 0
        u = current[k]
        trace[k, T_X] = x - d
        trace[k, T_Y] = buf[oldest]
        trace[k, T_V] = v - vd
        trace[k, T_U] = u
        trace[k, T_F] = f
        u_amp = u
        if cmd_delay > 0:
            u_amp = ubuf[uhead]
            ubuf[uhead] = u
            uhead = uhead + 1 if uhead + 1 < cmd_delay else 0
        x, v, d, vd, f, flips, head, _ = plant_period(
            sp, pc, friction, rng, u_amp, x, v, d, vd, f, flips, buf, head, delay
        )
    carry[C_X] = x
    carry[C_V] = v
    carry[C_D] = d
    carry[C_VD] = vd
    carry[C_F] = f
    carry[C_U] = current[-1] if current.size else carry[C_U]
    carry[C_HEAD] = head
    carry[C_UHEAD] = uhead
    carry[C_FLIPS] = flips
