"""The nominal stage's linear part as python-control systems: continuous, then sampled as
the compiled loop samples it.

Continuous plant (friction left out, or as the spring of its pre-sliding stiffness):

- rigid: ``m x'' = k_A i + F_d - k_f x``, measured ``x``;
- with a flexible mode (:class:`~nanostage.stage.FlexibleMode`): body 1 (``m1``, driven
  by the motor, carrying the friction and the force disturbance ``F_d``) and body 2
  (``m2``, seen by the interferometer) joined by a spring ``k`` and a damper ``c``,
  ``w^2 = k (m1 + m2) / (m1 m2)``, ``c = 2 zeta w mu``, ``mu = m1 m2 / (m1 + m2)``,
  ``m2 = mass_ratio * mass``:

  ``m1 x1'' = k_A i + F_d - k_f x1 - k (x1 - x2) - c (x1' - x2')``,
  ``m2 x2'' = k (x1 - x2) + c (x1' - x2')``, measured ``x2`` (non-collocated).

Sampled at the control period ``T`` with the input held (zero-order hold, the DAC taken
as unity): :func:`discrete_plant`. The loop reads, at control instant ``kT``, the sensor
sample taken ``measurement_delay`` sensor periods earlier, ``y_k = x(kT - D)`` with
``D = measurement_delay / sensor_rate``; with ``D = n T + r`` (``0 <= r < T``) and
``r > 0`` that is ``x((k - n - 1) T + (T - r))``, the plant's ZOH step over ``T - r``
taken from the state of period ``k - n - 1``: ``y_k = C Phi(T - r) x_{k-n-1} + C
Gamma(T - r) u_{k-n-1}`` (the modified z-transform, Franklin, Powell & Workman 1998,
sec. 4.5). A command delay of ``N`` periods puts ``z^-N`` before the plant.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    import control

    from ..friction import FrictionModel
    from ..stage import Stage

#: input and output names of the plant systems
CURRENT, FORCE = "u", "F_d"
MEASURED = "y"


def presliding_stiffness(friction: FrictionModel) -> float:
    """Small-signal stiffness of the friction at rest (N/m): the slope of its pre-sliding
    force at zero displacement, 0 for a model without pre-sliding (Coulomb, Stribeck).

    GMS: the sum of its elements' stiffnesses ``sum k_i`` (Al-Bender, Lampaert & Swevers
    2005); LuGre and the elasto-plastic model: the bristle stiffness ``sigma0``; Dahl:
    ``sigma``. The micro-damping is left out.

    Parameters
    ----------
    friction : FrictionModel
        The nominal stage's friction model.

    Returns
    -------
    float
        Stiffness (N/m), >= 0.
    """
    if hasattr(friction, "stiffnesses"):
        return float(sum(friction.stiffnesses))
    for name in ("bristle_stiffness", "sigma0", "stiffness"):
        value = getattr(friction, name, None)
        if value is not None:
            return float(value)
    return 0.0


def continuous_plant(stage: Stage, friction_stiffness: float = 0.0) -> control.StateSpace:
    """The stage's linear plant in continuous time, inputs ``[u, F_d]``, output ``y``.

    Parameters
    ----------
    stage : Stage
        The nominal stage: mass, force constant, flexible mode.
    friction_stiffness : float
        ``k_f`` (N/m), >= 0: the friction as a spring to ground on the driven body (its
        pre-sliding stiffness, :func:`presliding_stiffness`); 0 leaves the friction out.

    Returns
    -------
    control.StateSpace
        States ``[x, v]`` (rigid) or ``[x1, v1, x2, v2]`` (mode); inputs ``u`` (the current, A) and
        ``F_d`` (N), output the measured position ``y`` (m).
    """
    import control as ct

    from .. import _validate as check

    kf = check.nonnegative("friction_stiffness", friction_stiffness, "N/m")
    ka = stage.force_constant
    mode = stage.mode
    if mode is None:
        m = stage.mass
        A = np.array([[0.0, 1.0], [-kf / m, 0.0]])
        B = np.array([[0.0, 0.0], [ka / m, 1.0 / m]])
        C = np.array([[1.0, 0.0]])
    else:
        # from the physics of the module docstring (FlexibleMode's own matrices are the
        # kernel's; tests compare the two)
        m2 = mode.mass_ratio * stage.mass
        m1 = stage.mass - m2
        mu = m1 * m2 / stage.mass
        w = 2.0 * math.pi * mode.frequency
        k = w**2 * mu
        c = 2.0 * mode.damping * w * mu
        A = np.array(
            [
                [0.0, 1.0, 0.0, 0.0],
                [-(k + kf) / m1, -c / m1, k / m1, c / m1],
                [0.0, 0.0, 0.0, 1.0],
                [k / m2, c / m2, -k / m2, -c / m2],
            ]
        )
        B = np.array([[0.0, 0.0], [ka / m1, 1.0 / m1], [0.0, 0.0], [0.0, 0.0]])
        C = np.array([[0.0, 0.0, 1.0, 0.0]])
    return ct.ss(A, B, C, np.zeros((1, 2)), inputs=[CURRENT, FORCE], outputs=[MEASURED])


def delay_line(periods: int, dt: float, signal: str, output: str) -> control.StateSpace:
    """``z^-periods`` from ``signal`` to ``output`` at sample time ``dt`` (a pure gain of 1
    for 0 periods)."""
    import control as ct

    n = int(periods)
    if n == 0:
        return ct.ss([], [], [], [[1.0]], dt, inputs=[signal], outputs=[output])
    A = np.eye(n, k=-1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = np.zeros((1, n))
    C[0, -1] = 1.0
    return ct.ss(A, B, C, [[0.0]], dt, inputs=[signal], outputs=[output])


def discrete_plant(stage: Stage, friction_stiffness: float = 0.0) -> control.StateSpace:
    """The plant as the compiled loop samples it, at the control period ``T``.

    Inputs ``[i, F_d]`` held over each control period (ZOH; the current after the command
    delay), output the sample the controller reads at ``kT`` (the measurement delay in
    sensor samples, as in the loop's delay line); see the module docstring.

    Parameters
    ----------
    stage : Stage
        The nominal stage.
    friction_stiffness : float
        See :func:`continuous_plant`.

    Returns
    -------
    control.StateSpace
        Discrete system with ``dt = T``, inputs ``u`` (A, the current as commanded:
        the command delay included) and ``F_d`` (N), output ``y`` (m).
    """
    import control as ct

    T = stage.control_period
    plant = continuous_plant(stage, friction_stiffness)
    held = ct.c2d(plant, T, method="zoh")
    D = stage.measurement_delay / stage.sensor_rate
    n = math.floor(D / T * (1 + 1e-12))
    r = D - n * T
    if r > 1e-12 * T:
        # y_k = C Phi(T - r) x_{k-n-1} + C Gamma(T - r) u_{k-n-1}: the state at the end of
        # the period, read T - r into it
        part = ct.c2d(plant, T - r, method="zoh")
        sampled = ct.ss(held.A, held.B, plant.C @ part.A, plant.C @ part.B, T)
        n += 1
    else:
        sampled = ct.ss(held.A, held.B, plant.C, np.zeros((1, 2)), T)
    sampled = ct.ss(
        sampled.A, sampled.B, sampled.C, sampled.D, T, inputs=["u_plant", FORCE], outputs=["x_s"]
    )
    out = delay_line(n, T, "x_s", MEASURED)
    command = delay_line(stage.command_delay, T, CURRENT, "u_plant")
    return ct.interconnect(
        [command, sampled, out],
        inplist=[CURRENT, FORCE],
        outlist=[MEASURED],
        inputs=[CURRENT, FORCE],
        outputs=[MEASURED],
        name="plant",
    )
