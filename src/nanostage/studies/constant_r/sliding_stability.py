"""The closed loop linearised about steady sliding: how much negative friction slope it takes.

A friction curve that falls with the speed (the Stribeck effect) acts on the loop as a
negative damping ``-c``. Linearising the sampled loop (plant, ZOH, delay line, PID and,
optionally, the stationary Kalman observer) about steady sliding gives a linear map per
control period; :func:`sliding_loop_poles` returns its eigenvalues and
:func:`critical_negative_slope` the steepest falling slope the loop tolerates. The
constant-R study (:mod:`nanostage.studies.constant_r`) uses these limits to explain
when the constant-R observer oscillates at speed.
"""

from __future__ import annotations

import math

import numpy as np

from ... import _validate as check
from ...compensators import KalmanFrictionObserver
from ...control import PID
from ...stage import Stage

#: eigenvalues this close to z = 1 are the observer's unexcited dF/dt random walk
_MARGINAL = 1e-6


def _sliding_step_matrix(stage, pid, observer, slope, r_factor) -> np.ndarray:
    """Linear map of the loop state over one control period (see sliding_loop_poles)."""
    from scipy.linalg import expm  # at call time: keeps `import nanostage` light

    T = stage.control_period
    ns = stage.samples_per_control
    d = stage.measurement_delay
    m, kA = stage.mass, stage.force_constant
    # m dv/dt = kA u - slope v, exact over one sensor sample with u held
    M = np.zeros((3, 3))
    M[0, 1] = 1.0
    M[1, 1] = -slope / m
    M[1, 2] = kA / m
    E = expm(M * (T / ns))
    Phi, Gam = E[:2, :2], E[:2, 2]
    kp, ki, kd, _, tau = pid.pack(T)[:5]
    use_obs = observer is not None
    if use_obs:
        K = observer.steady_state_gain(observer.R * r_factor)
        Fo, Bo = observer.F, observer.B
    nb = d + 1
    n = 2 + nb + 4 + (4 if use_obs else 0)

    # state: x, v, the last d+1 sensor samples (newest first), u, I, D, e_prev, observer x
    def step(s: np.ndarray) -> np.ndarray:
        xp, buf = s[:2], s[2 : 2 + nb]
        u, integ, deriv, e_prev = s[2 + nb : 6 + nb]
        y = buf[d]
        f_hat = 0.0
        xo = s[6 + nb :]
        if use_obs:
            # x- = F x + B u_prev, x = x- + K (y - x-_0)
            xo = Fo @ xo + Bo * u
            xo = xo + K * (y - xo[0])
            f_hat = xo[2]
        e = -y
        deriv = ((2 * tau - T) * deriv + 2 * kd * (e - e_prev)) / (2 * tau + T)
        integ = integ + ki * T * e
        # the feedforward divides by the observer's own (nominal) k_A
        u = kp * e + integ + deriv + (f_hat / observer.force_constant if use_obs else 0.0)
        for _ in range(ns):
            xp = Phi @ xp + Gam * u
            buf = np.concatenate(([xp[0]], buf[:-1]))
        return np.concatenate((xp, buf, [u, integ, deriv, e], xo))

    return np.column_stack([step(col) for col in np.eye(n)])


def sliding_loop_poles(
    stage: Stage,
    pid: PID,
    observer: KalmanFrictionObserver | None = None,
    *,
    friction_slope: float = 0.0,
    r_factor: float = 1.0,
) -> np.ndarray:
    """Poles (z-plane, per control period) of the loop linearised about steady sliding.

    Plant ``m dv/dt = k_A i - c v`` with ``c = friction_slope`` (the friction's
    ``dF/dv`` about the sliding speed; its constant part is taken up by the integrator or
    the observer), integrated exactly over each sensor sample, sampled with the stage's
    delay; the PID as in the compiled kernel (no saturation, ``g = 1``); the observer
    with its stationary gain for ``R * r_factor`` and ``i_ff = F_hat / k_A``. The DAC,
    noise and ripple are left out. ``r_factor = VelocityScaledR.factor(v)`` gives the
    velocity-scaled observer at speed ``v`` (401 at 0.4 mm/s for the paper's law).

    Parameters
    ----------
    stage : Stage
        Mass, force constant, rates and delay.
    pid : PID
        The controller.
    observer : KalmanFrictionObserver, optional
        The friction observer; PID alone if omitted.
    friction_slope : float
        ``c = dF/dv`` (N s/m); negative in the Stribeck regime.
    r_factor : float
        Factor on the observer's ``R``, > 0.

    Returns
    -------
    numpy.ndarray
        Eigenvalues of the one-period state map (complex); the loop is stable when all
        lie inside the unit circle.
    """
    if not isinstance(stage, Stage) or not isinstance(pid, PID):
        raise ValueError("stage must be a nanostage.Stage and pid a nanostage.PID")
    if observer is not None and abs(observer.period - stage.control_period) > (
        1e-12 * stage.control_period
    ):
        raise ValueError(
            f"observer period must equal the stage's control period ({stage.control_period!r}"
            f" s), got {observer.period!r}"
        )
    c = check.finite("friction_slope", friction_slope, "N s/m")
    r = check.positive("r_factor", r_factor)
    A = _sliding_step_matrix(stage, pid, observer, c, r)
    return np.linalg.eigvals(A)


def _growth(poles: np.ndarray, period: float) -> tuple[float, float]:
    """Largest |z| (modes at z = 1 excluded) and its frequency (Hz)."""
    z = poles[np.abs(poles - 1.0) > _MARGINAL]
    i = int(np.argmax(np.abs(z)))
    return float(abs(z[i])), float(abs(np.angle(z[i])) / (2 * math.pi * period))


def critical_negative_slope(
    stage: Stage,
    pid: PID,
    observer: KalmanFrictionObserver | None = None,
    *,
    r_factor: float = 1.0,
    upper: float = 1e6,
) -> tuple[float, float]:
    """Steepest falling friction curve the linearised sliding loop tolerates.

    Bisection on ``c`` in :func:`sliding_loop_poles` with ``friction_slope = -c`` for
    the ``c`` at which a pole leaves the unit circle (to 1e-4 relative). Poles within
    1e-6 of ``z = 1`` are left out: they are the observer's ``dF/dt`` random walk, whose
    gain is nearly zero with the paper's tuning.

    Parameters
    ----------
    stage : Stage
        The plant.
    pid : PID
        The controller.
    observer : KalmanFrictionObserver, optional
        The friction observer; PID alone if omitted.
    r_factor : float
        Factor on the observer's ``R`` (e.g. 401 for the paper's law at 0.4 mm/s).
    upper : float
        Largest ``c`` searched (N s/m).

    Returns
    -------
    slope : float
        ``-dF/dv`` at the stability limit (N s/m, positive); ``inf`` if stable up to
        ``upper``, 0 if unstable already with ``c = 0``.
    frequency_hz : float
        Frequency of the pole that crosses (Hz), NaN for ``inf`` or 0.
    """
    T = stage.control_period

    def radius(c: float) -> tuple[float, float]:
        return _growth(
            sliding_loop_poles(stage, pid, observer, friction_slope=-c, r_factor=r_factor), T
        )

    if radius(0.0)[0] >= 1.0:
        return 0.0, math.nan
    lo, hi = 0.0, 100.0
    while radius(hi)[0] < 1.0:
        lo, hi = hi, 2 * hi
        if hi > upper:
            return math.inf, math.nan
    while hi - lo > 1e-4 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if radius(mid)[0] < 1.0 else (lo, mid)
    return hi, radius(hi)[1]


# -- figure -------------------------------------------------------------------------------
