"""Fits of the dynamic friction models LuGre and GMS to an estimated friction force.

The model is driven by the RTS-smoothed velocity of a
:class:`~nanostage.identify.estimate.FrictionEstimate` through
:func:`nanostage.friction.response` (the compiled step of the simulator) and its force
plus the offset compared with the smoothed friction at every sample, starting from the
Stribeck fit (:func:`~nanostage.identify.stribeck_fit.fit_stribeck`); GMS has 4 elements,
the parabolic virgin curve and no frictional lag (``attraction = inf``). The bounded least
squares and its uncertainty are those of :mod:`nanostage.identify._least_squares`.

Most of a fit's simulations are its finite-difference Jacobians, one simulation per
parameter. :class:`_Responses` remembers the latest simulations: a trial point whose
model equals one simulated (only the offset moved) reuses its force, and a LuGre model
that differs from a simulated one only in ``sigma1`` or ``sigma2`` (which change the
force but not the bristle state) gets its force from that run's state terms
(:func:`nanostage.identify._kernels.lugre_states`): the same bits as a new simulation,
three of a LuGre Jacobian's eight simulations and one of GMS's seven saved.

References
----------
.. [1] C. Canudas de Wit, H. Olsson, K. J. Astrom, P. Lischinsky, IEEE TAC 40(3), 1995.
.. [2] F. Al-Bender, V. Lampaert, J. Swevers, IEEE TAC 50(11), 2005.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..friction import GMS, FrictionModel, LuGre, response
from ..friction._kernels.lugre import SIGMA0, SIGMA1, SIGMA2
from . import _kernels
from ._least_squares import FitProblem, solve
from .fit_result import FitResult
from .stribeck_fit import slowest_resolved_speed

if TYPE_CHECKING:  # pragma: no cover
    from .estimate import FrictionEstimate

GMS_ELEMENTS = 4


class _Responses:
    """Friction responses to one velocity history, the latest simulations remembered.

    ``self(model)`` is ``response(model, velocity, dt)``, bit for bit. A model packed
    like one of the last :attr:`KEPT` simulated reuses that force; a LuGre model equal
    to a simulated one but for ``sigma1`` and ``sigma2`` reuses its ``z`` and ``dz/dt``
    (``F = sigma0 z + sigma1 dz/dt + sigma2 v``, the step's own expression and order).

    Parameters
    ----------
    velocity : numpy.ndarray
        Contiguous velocity history (m/s).
    dt : float
        Step length (s).
    """

    #: simulations remembered: a Jacobian's own (one per parameter) and its base point
    KEPT = 16

    def __init__(self, velocity: np.ndarray, dt: float) -> None:
        self.v = velocity
        self.dt = dt
        self.kept: dict[bytes, tuple[np.ndarray, ...]] = {}
        self.simulations = 0

    def _remember(self, key: bytes, value: tuple[np.ndarray, ...]) -> None:
        self.kept[key] = value
        if len(self.kept) > self.KEPT:
            del self.kept[next(iter(self.kept))]  # the oldest

    def __call__(self, model: FrictionModel) -> np.ndarray:
        p = model.pack()
        if isinstance(model, LuGre):
            # the state depends on everything but sigma1 and sigma2
            q = p.copy()
            q[SIGMA1] = q[SIGMA2] = 0.0
            key = q.tobytes()
            if key not in self.kept:
                z, zdot = np.empty_like(self.v), np.empty_like(self.v)
                _kernels.lugre_states(p, self.v, self.dt, z, zdot)
                self.simulations += 1
                self._remember(key, (z, zdot))
            z, zdot = self.kept[key]
            return p[SIGMA0] * z + p[SIGMA1] * zdot + p[SIGMA2] * self.v
        key = bytes([model.code]) + p.tobytes()
        if key not in self.kept:
            self.simulations += 1
            self._remember(key, (response(model, self.v, self.dt),))
        return self.kept[key][0]


def _dynamic(
    est: FrictionEstimate,
    name: str,
    names: tuple[str, ...],
    p0,
    lower,
    upper,
    to_si,
    build: Callable[[np.ndarray], FrictionModel],
    max_nfev: int,
    method: str,
) -> FitResult:
    v = np.ascontiguousarray(est.velocity_smoothed)
    data = est.friction_smoothed
    responses = _Responses(v, est.log.period)

    def predict(th):
        try:
            model = build(th)
        except ValueError:  # a trial point outside a model's own validity: penalise
            return np.full(data.size, 1e6 * float(np.abs(data).max() + 1.0))
        return responses(model) + th[-1]

    prob = FitProblem(
        names, np.asarray(p0, float), np.asarray(lower), np.asarray(upper), to_si, predict
    )
    values, errors, at_bound, rms, ok, si = solve(prob, data, max_nfev)
    return FitResult(
        name=name,
        friction=build(si),
        offset=values["offset_n"],
        values=values,
        std_errors=errors,
        rms_residual=rms,
        n_samples=int(data.size),
        method=method,
        at_bound=at_bound,
        success=ok,
        velocity=v,
        data=data,
        model=predict(si),
        time=est.time,
    )


def fit_lugre(est: FrictionEstimate, stribeck: FitResult, *, max_nfev: int = 300) -> FitResult:
    """Fit LuGre (bristle stiffness and damping added to the Stribeck fit) by simulating
    it with the smoothed velocity against the smoothed friction.

    Parameters
    ----------
    est : FrictionEstimate
        Observer and smoother over the log.
    stribeck : FitResult
        The Stribeck fit: the starting point.
    max_nfev : int
        Budget of simulations.

    Returns
    -------
    FitResult
        ``bristle_stiffness_n_per_m``, ``bristle_damping_n_s_per_m``, the Stribeck
        parameters and ``offset_n``.
    """
    s = stribeck.values
    res = max(math.sqrt(est.config.R), 1e-12)
    if est.tuning is not None and est.tuning.resolution > 0:
        res = max(res, est.tuning.resolution)
    span = float(np.ptp(est.log.position)) or 1.0
    fc = s["coulomb_force_n"]
    fmax = max(float(np.abs(est.friction_smoothed).max()), fc)
    vmax = float(np.abs(est.velocity_smoothed).max()) or 1.0
    delta = s["stribeck_exponent"]
    vmin = max(slowest_resolved_speed(est), 1e-9 * vmax)
    m = est.mass
    names = (
        "bristle_stiffness_n_per_m",
        "bristle_damping_n_s_per_m",
        "coulomb_force_n",
        "static_force_n",
        "stribeck_velocity_m_s",
        "stribeck_exponent",
        "viscous_n_s_per_m",
        "offset_n",
    )

    # fit coordinates: log10 sigma0, damping ratio zeta (sigma1 = 2 zeta sqrt(sigma0 m)),
    # Fc, Fs - Fc, log10 vs, delta, sigma2, offset
    def to_si(p):
        s0 = 10.0 ** p[0]
        return np.array(
            [s0, 2 * p[1] * math.sqrt(s0 * m), p[2], p[2] + p[3], 10.0 ** p[4], p[5], p[6], p[7]]
        )

    def build(th):
        return LuGre(th[0], th[1], th[6], th[2], max(th[3], th[2]), th[4], th[5])

    # pre-sliding distance Fc / sigma0 between 1e-3 resolution and 1e-2 of the travel
    lo_s0, hi_s0 = math.log10(fc / (1e-2 * span)), math.log10(fc / (1e-3 * res))
    p0 = [
        min(max(math.log10(fc / (10 * res)), lo_s0), hi_s0),
        0.5,
        fc,
        s["static_force_n"] - fc,
        math.log10(s["stribeck_velocity_m_s"]),
        delta,
        s["viscous_n_s_per_m"],
        s["offset_n"],
    ]
    lower = [lo_s0, 0.0, 1e-9 * fmax, 0.0, math.log10(vmin), 0.2, 0.0, -fmax]
    upper = [hi_s0, 2.0, fmax, fmax, math.log10(vmax), 5.0, 10 * fmax / vmax, fmax]
    return _dynamic(
        est,
        "lugre",
        names,
        p0,
        lower,
        upper,
        to_si,
        build,
        max_nfev,
        "least squares: LuGre driven by the smoothed velocity vs the smoothed friction",
    )


def fit_gms(est: FrictionEstimate, stribeck: FitResult, *, max_nfev: int = 300) -> FitResult:
    """Fit GMS through :meth:`GMS.from_presliding` by simulating it with the smoothed
    velocity against the smoothed friction.

    Parameters
    ----------
    est : FrictionEstimate
        Observer and smoother over the log.
    stribeck : FitResult
        The Stribeck fit: the starting point.
    max_nfev : int
        Budget of simulations.

    Returns
    -------
    FitResult
        ``coulomb_force_n``, ``static_force_n``, ``presliding_distance_m``,
        ``stribeck_velocity_m_s``, ``stribeck_exponent``, ``viscous_n_s_per_m``,
        ``offset_n`` (4 elements,
        parabolic virgin curve, ``attraction = inf``).
    """
    s = stribeck.values
    res = max(math.sqrt(est.config.R), 1e-12)
    if est.tuning is not None and est.tuning.resolution > 0:
        res = max(res, est.tuning.resolution)
    span = float(np.ptp(est.log.position)) or 1.0
    fc = s["coulomb_force_n"]
    fmax = max(float(np.abs(est.friction_smoothed).max()), fc)
    vmax = float(np.abs(est.velocity_smoothed).max()) or 1.0
    delta = s["stribeck_exponent"]
    vmin = max(slowest_resolved_speed(est), 1e-9 * vmax)
    names = (
        "coulomb_force_n",
        "static_force_n",
        "presliding_distance_m",
        "stribeck_velocity_m_s",
        "stribeck_exponent",
        "viscous_n_s_per_m",
        "offset_n",
    )

    def to_si(p):
        return np.array([p[0], p[0] + p[1], 10.0 ** p[2], 10.0 ** p[3], p[4], p[5], p[6]])

    def build(th):
        return GMS.from_presliding(
            coulomb_force=th[0],
            static_force=max(th[1], th[0]),
            presliding_distance=th[2],
            n_elements=GMS_ELEMENTS,
            stribeck_velocity=th[3],
            stribeck_exponent=th[4],
            viscous_coefficient=th[5],
        )

    lo_d, hi_d = math.log10(1e-3 * res), math.log10(1e-2 * span)
    p0 = [
        fc,
        s["static_force_n"] - fc,
        min(max(math.log10(20 * res), lo_d), hi_d),
        math.log10(s["stribeck_velocity_m_s"]),
        delta,
        s["viscous_n_s_per_m"],
        s["offset_n"],
    ]
    lower = [1e-9 * fmax, 0.0, lo_d, math.log10(vmin), 0.2, 0.0, -fmax]
    upper = [fmax, fmax, hi_d, math.log10(vmax), 5.0, 10 * fmax / vmax, fmax]
    return _dynamic(
        est,
        "gms",
        names,
        p0,
        lower,
        upper,
        to_si,
        build,
        max_nfev,
        f"least squares: GMS ({GMS_ELEMENTS} elements, from_presliding, attraction inf) "
        "driven by the smoothed velocity vs the smoothed friction",
    )
