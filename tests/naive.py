"""Slow, obvious twins of the compiled kernels, written from the documented equations.

Plain Python and NumPy (SciPy's expm for the flexible mode) only; nothing here imports a
nanostage kernel. Tests compare the compiled code against these.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from scipy.linalg import expm


def stribeck_g(v, Fc, Fs, vs, delta):
    """g(v) = Fc + (Fs - Fc) exp(-|v/vs|^delta)."""
    return Fc + (Fs - Fc) * math.exp(-(abs(v / vs) ** delta))


class LuGreTwin:
    """LuGre with z integrated exactly for held v (Canudas de Wit et al. 1995, eqs. 2-4)."""

    def __init__(self, sigma0, sigma1, sigma2, Fc, Fs, vs, delta=2.0):
        self.p = (sigma0, sigma1, sigma2, Fc, Fs, vs, delta)
        self.z = 0.0

    def step(self, v, f_hold, dt):
        sigma0, sigma1, sigma2, Fc, Fs, vs, delta = self.p
        g = stribeck_g(v, Fc, Fs, vs, delta)
        a = sigma0 * abs(v) / g
        z_ss = math.copysign(g / sigma0, v) if v != 0 else 0.0
        # z(dt) = z_ss + (z - z_ss) exp(-a dt)
        self.z = z_ss + (self.z - z_ss) * math.exp(-a * dt)
        zdot = v - a * self.z
        return sigma0 * self.z + sigma1 * zdot + sigma2 * v


class StribeckTwin:
    """Stribeck + viscous with Karnopp's stick rule, as documented in Stribeck."""

    def __init__(self, Fc, Fs, vs, delta=2.0, sigma2=0.0, v_stick=1e-9):
        self.p = (Fc, Fs, vs, delta, sigma2, v_stick)

    def step(self, v, f_hold, dt):
        Fc, Fs, vs, delta, sigma2, v_stick = self.p
        sign = math.copysign(1.0, v) if v != 0 else 0.0
        f_slide = sign * stribeck_g(v, Fc, Fs, vs, delta) + sigma2 * v
        if abs(v) <= v_stick or v * (f_hold - f_slide) < 0:
            return min(max(f_hold, -Fs), Fs)
        return f_slide


class GMSTwin:
    """Generalized Maxwell-slip, element by element (Al-Bender et al. 2005), v held.

    Sticking: z += v dt until k z reaches alpha g(v) on the side v pushes, then it slips.
    Slipping: k z relaxes to alpha g(v) sgn(v) as exp(-C t / g(v)); frozen at v = 0; a
    velocity reversal makes the element stick again.
    """

    def __init__(self, model):
        self.m = model
        n = len(model.stiffnesses)
        self.z = [0.0] * n
        self.slip = [0.0] * n  # 0 sticking, +-1 slipping direction
        self.damping = list(model.damping) if model.damping is not None else [0.0] * n

    def step(self, v, f_hold, dt):
        m = self.m
        g = stribeck_g(v, m.coulomb_force, m.static_force, m.stribeck_velocity, m.stribeck_exponent)
        sv = math.copysign(1.0, v) if v != 0 else 0.0
        total = m.viscous_coefficient * v
        for i, (k, alpha) in enumerate(zip(m.stiffnesses, m.fractions, strict=True)):
            z, slip, zdot = self.z[i], self.slip[i], 0.0
            limit = alpha * g / k
            if slip != 0 and sv == -slip:
                slip = 0.0
            if slip == 0 and sv != 0 and sv * z >= limit:
                slip = sv
            if slip == 0:
                z, zdot = z + v * dt, v
                if sv != 0 and sv * z >= limit:
                    z, zdot, slip = sv * limit, 0.0, sv
            elif sv != 0:
                rate = m.attraction / g
                gap = (z - sv * limit) * math.exp(-rate * dt)
                z = sv * limit + gap
                zdot = -rate * gap if gap != 0 else 0.0
            self.z[i], self.slip[i] = z, slip
            total += k * z + self.damping[i] * zdot
        return total


def hall_factor(x, pitch):
    """Six-step commutation: cos(theta - theta_hat), theta_hat the centre of the 60-degree
    Hall sector holding theta = 2 pi x / pitch; 1 for ideal commutation (pitch 0)."""
    if pitch == 0:
        return 1.0
    theta = 2 * math.pi * x / pitch
    sector = math.floor(theta / (math.pi / 3))
    return math.cos(theta - (sector + 0.5) * math.pi / 3)


class TwoBodyTwin:
    """The flexible mode in absolute coordinates z = (x1, v1, x2, v2), ZOH of the force on
    body 1 by Van Loan's expm([[A, B], [0, 0]] dt); body 1 clamped: body 2 on its spring."""

    def __init__(self, mode, total_mass, dt):
        m1, m2 = (1 - mode.mass_ratio) * total_mass, mode.mass_ratio * total_mass
        w = 2 * math.pi * mode.frequency
        mu = m1 * m2 / (m1 + m2)
        k, c = w**2 * mu, 2 * mode.damping * w * mu
        a = np.array(
            [
                [0, 1, 0, 0],
                [-k / m1, -c / m1, k / m1, c / m1],
                [0, 0, 0, 1],
                [k / m2, c / m2, -k / m2, -c / m2],
            ]
        )
        aug = np.zeros((5, 5))
        aug[:4, :4] = a
        aug[1, 4] = 1 / m1
        e = expm(aug * dt)
        self.ad, self.bd = e[:4, :4], e[:4, 4]
        # (x2 - x1, v2) with x1 fixed: m2 x2'' = -k (x2 - x1) - c v2
        self.clamped = expm(np.array([[0, 1], [-k / m2, -c / m2]]) * dt)

    def step(self, z, f_motor, friction, dt):
        """One substep; returns the new z and the friction force."""
        # the friction force that leaves v1 = 0 at the end of the free substep
        f_hold = f_motor + self.ad[1] @ z / self.bd[1]
        f = friction.step(z[1], f_hold, dt)
        if z[1] == 0 and f == f_hold:
            e, v2 = self.clamped @ np.array([z[2] - z[0], z[3]])
            return np.array([z[0], 0.0, z[0] + e, v2]), f
        return self.ad @ z + self.bd * (f_motor - f), f


def quantize(value, step):
    """Round to a multiple of step (identity for step 0)."""
    return step * math.floor(value / step + 0.5) if step > 0 else value


def closed_loop(stage, ref, pid, observer, friction, seed):
    """The multirate loop of nanostage.simulate, written plainly (SI units, NumPy).

    ``stage`` is the plant; the controller side reads only ``pid`` (its gains and output
    limit) and ``observer`` (its model, its own k_A for the feedforward), never ``stage``.
    Returns an array with columns ref, x, y, v, u, F, F_hat, innovation per control step;
    with a flexible mode x and v are the sensed body's (body 2), F acts on body 1, u is the
    controller's command (the amplifier applies it ``command_delay`` periods later).
    """
    # the documented noise: per sensor sample a force draw, then a sensor draw, from
    # default_rng(seed); a source that is off draws nothing
    rng = np.random.default_rng(seed)
    m, ka = stage.mass, stage.force_constant
    i_max, lsb = stage.current_limit, stage.current_lsb
    ratio, nsub, delay = stage.samples_per_control, stage.substeps, stage.measurement_delay
    dt = 1.0 / stage.sensor_rate / nsub
    T = stage.control_period
    tau = 1.0 / (2 * math.pi * pid.derivative_cutoff_hz)

    x, v, f = ref[0], 0.0, 0.0
    two = None if stage.mode is None else TwoBodyTwin(stage.mode, m, dt)
    z = np.array([x, 0.0, x, 0.0])
    # the amplifier applies the command of command_delay periods ago (zeros before)
    pending = deque([0.0] * stage.command_delay)
    samples = [quantize(x, stage.sensor_resolution)] * (delay + 1)
    integral = deriv = e_prev = 0.0
    u = 0.0
    if observer is not None:
        F, B, H, Q = observer.F, observer.B, observer.H, observer.Q
        xh = observer.x0.copy()
        xh[0] += ref[0]
        P = observer.P0.copy()
    out = np.zeros((ref.size, 8))
    for k in range(ref.size):
        y = samples[-1 - delay]
        f_hat = innov = 0.0
        if observer is not None:
            # predict with the previous command, then update with the sample
            xh = F @ xh + B * u
            P = F @ P @ F.T + Q
            R = observer.R
            sched = observer.r_schedule
            if hasattr(sched, "reference_velocity"):
                R = R * min(
                    1 + (abs(xh[1]) / sched.reference_velocity) ** sched.exponent,
                    sched.max_factor,
                )
            innov = y - H @ xh
            S = H @ P @ H + R
            K = P @ H / S
            xh = xh + K * innov
            IKH = np.eye(4) - np.outer(K, H)
            P = IKH @ P @ IKH.T + R * np.outer(K, K)
            f_hat = xh[2]
        e = ref[k] - y
        # PID: backward-Euler integral, Tustin derivative, conditional integration
        d_new = ((2 * tau - T) * deriv + 2 * pid.kd * (e - e_prev)) / (2 * tau + T)
        i_new = integral + pid.ki * T * e
        u_ff = 0.0 if observer is None else f_hat / observer.force_constant
        u_cmd = pid.kp * e + i_new + d_new + u_ff
        u_lim = pid.output_limit
        if u_cmd > u_lim:
            i_new = integral if e > 0 else i_new
            u_cmd = u_lim
        elif u_cmd < -u_lim:
            i_new = integral if e < 0 else i_new
            u_cmd = -u_lim
        integral, deriv, e_prev = i_new, d_new, e
        u = min(max(quantize(u_cmd, lsb), -i_max), i_max)
        if two is None:
            out[k] = (ref[k], x, y, v, u, f, f_hat, innov)
        else:
            out[k] = (ref[k], z[2], y, z[3], u, f, f_hat, innov)
        pending.append(u)
        u_amp = pending.popleft()
        for _ in range(ratio):
            f_dist = stage.force_noise * rng.standard_normal() if stage.force_noise > 0 else 0.0
            for _ in range(nsub):
                x1 = x if two is None else z[0]
                ripple = stage.ripple_amplitude * math.sin(2 * math.pi * x1 / stage.ripple_period)
                hall = hall_factor(x1, stage.hall_pitch)
                f_motor = ka * (u_amp + stage.offset_current) * hall + f_dist + ripple
                if two is not None:
                    z, f = two.step(z, f_motor, friction, dt)
                    continue
                f_hold = f_motor + m * v / dt
                f = friction.step(v, f_hold, dt)
                # v + dt (f_motor - F) / m, in the kernel's form (exact 0 when sticking)
                v = dt * (f_hold - f) / m
                x = x + dt * v
            noise = stage.sensor_noise * rng.standard_normal() if stage.sensor_noise > 0 else 0.0
            sensed = x if two is None else z[2]
            samples.append(quantize(sensed + noise, stage.sensor_resolution))
    return out


def recorded(result):
    """A SimulationResult's signals in the column order of :func:`closed_loop`."""
    return np.column_stack(
        [
            result.reference,
            result.position,
            result.measured_position,
            result.velocity,
            result.current,
            result.friction,
            result.friction_estimate,
            result.innovation,
        ]
    )
