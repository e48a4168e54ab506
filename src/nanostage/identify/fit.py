"""Nonlinear fits of Stribeck, LuGre and GMS friction to an estimated friction force.

The data are the RTS-smoothed velocity and friction of a
:class:`~nanostage.estimate.FrictionEstimate` (the observer's lag removed). Each fit is a
bounded ``scipy.optimize.least_squares`` (trust-region reflective) on well-scaled
parameters (logarithms of velocities, stiffnesses and distances); the reported
parameters are SI values with names and units.

- Stribeck: ``F = sgn(v) (Fc + (Fs - Fc) exp(-|v/vs|^delta)) + sigma2 v + offset`` on the
  samples whose speed exceeds 3 standard deviations of the smoothed velocity (the sign
  of ``v`` is known there);
- LuGre and GMS: the model is driven by the smoothed velocity through
  :func:`nanostage.friction.response` (the compiled step of the simulator) and its
  force plus the offset compared with the smoothed friction at every sample, starting
  from the Stribeck fit; GMS has 4 elements, the parabolic virgin curve and no
  frictional lag (``attraction = inf``).

Uncertainty: ``cov = s^2 (J'J)^-1`` with ``J`` the Jacobian at the solution and
``s^2 = |r|^2 / (n - p)``, carried to the SI parameters by the Jacobian of the transform.
It assumes independent residuals; the residuals of a smoothed friction are correlated over
the observer's time constant, so the standard errors are optimistic (lower bounds).
A parameter that ends on a bound is listed in ``at_bound``; its standard error is then
not meaningful.

References
----------
.. [1] B. Armstrong-Helouvry, P. Dupont, C. Canudas de Wit, Automatica 30(7), 1994.
.. [2] C. Canudas de Wit, H. Olsson, K. J. Astrom, P. Lischinsky, IEEE TAC 40(3), 1995.
.. [3] F. Al-Bender, V. Lampaert, J. Swevers, IEEE TAC 50(11), 2005.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..friction import GMS, Coulomb, FrictionModel, LuGre, Stribeck, response

if TYPE_CHECKING:  # pragma: no cover
    from .estimate import FrictionEstimate
    from .idim import IDIMResult

MODELS = ("coulomb-viscous", "stribeck", "lugre", "gms")
GMS_ELEMENTS = 4
MAX_FIT_SAMPLES = 6000  # residual samples of the static fit (thinned evenly beyond this)


@dataclass(frozen=True, eq=False)
class FitResult:
    """One identified friction model with its parameters, uncertainty and fit quality.

    Parameters
    ----------
    name : str
        ``coulomb-viscous``, ``stribeck``, ``lugre`` or ``gms``.
    friction : FrictionModel
        The identified model (without the offset).
    offset : float
        Force offset identified with it (N): the data are ``friction + offset``.
    values : dict of str to float
        Parameters in SI with their unit in the name.
    std_errors : dict of str to float
        Their standard errors.
    rms_residual : float
        RMS of data minus model over the fitted samples (N).
    n_samples : int
        Samples in the fit.
    method : str
        How it was fitted.
    at_bound : tuple of str
        Parameters that ended on a bound of the search.
    success : bool
        The optimiser's convergence flag.
    velocity, data, model : numpy.ndarray
        The fitted samples: velocity (m/s), data (N) and model (N), for plots.
    time : numpy.ndarray, optional
        Their times (s), for the dynamic fits.
    """

    name: str
    friction: FrictionModel
    offset: float
    values: dict[str, float]
    std_errors: dict[str, float]
    rms_residual: float
    n_samples: int
    method: str
    at_bound: tuple[str, ...] = ()
    success: bool = True
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    data: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    model: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    time: np.ndarray | None = field(default=None, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """Parameters with standard errors and fit quality as plain values.

        Returns
        -------
        dict
            For ``identification.json``.
        """
        return {
            "method": self.method,
            "parameters": {
                k: {"value": v, "std_error": _finite_or_none(self.std_errors.get(k))}
                for k, v in self.values.items()
            },
            "unidentified": [k for k, e in self.std_errors.items() if not math.isfinite(e)],
            "rms_residual_n": self.rms_residual,
            "n_samples": self.n_samples,
            "at_bound": list(self.at_bound),
            "converged": self.success,
        }


def _finite_or_none(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else x


def slowest_resolved_speed(est: FrictionEstimate) -> float:
    """Three times the median standard deviation of the smoothed velocity (m/s): below it
    the sign of the velocity, and so any Stribeck effect, is not resolved by the data."""
    return 3.0 * float(np.median(est.velocity_smoothed_std))


def from_idim(idim: IDIMResult) -> FitResult:
    """The Coulomb-viscous model of an IDIM-LS result.

    Parameters
    ----------
    idim : IDIMResult
        The least-squares identification.

    Returns
    -------
    FitResult
        ``coulomb-viscous`` with mass, Fv, Fc and offset and their standard errors.
    """
    fc = idim.values["coulomb_force_n"]
    fv = idim.values["viscous_n_s_per_m"]
    if fc <= 0 or fv < 0:
        raise ValueError(
            "IDIM-LS found no dissipative friction (coulomb_force_n = "
            f"{fc:.4g}, viscous_n_s_per_m = {fv:.4g}); the log may not excite the friction"
        )
    u = idim.used
    return FitResult(
        name="coulomb-viscous",
        friction=Coulomb(coulomb_force=fc, viscous_coefficient=fv),
        offset=idim.values["offset_n"],
        values=dict(idim.values),
        std_errors=dict(idim.std_errors),
        rms_residual=idim.rms_residual,
        n_samples=idim.n_used,
        method="IDIM-LS on the filtered position (linear least squares)",
        velocity=idim.velocity[u],
        data=(idim.force - idim.values["mass_kg"] * idim.acceleration)[u],
        model=(idim.predicted - idim.values["mass_kg"] * idim.acceleration)[u],
    )


# -- the generic bounded fit with uncertainty ------------------------------------------
@dataclass(frozen=True)
class _Problem:
    names: tuple[str, ...]  # SI parameter names
    p0: np.ndarray  # initial point in the fit coordinates
    lower: np.ndarray
    upper: np.ndarray
    to_si: Callable[[np.ndarray], np.ndarray]  # fit coordinates -> SI values
    predict: Callable[[np.ndarray], np.ndarray]  # SI values -> model at the data samples


def _solve(problem: _Problem, data: np.ndarray, max_nfev: int):
    from scipy.optimize import least_squares

    p0 = np.clip(problem.p0, problem.lower, problem.upper)

    def resid(p):
        return problem.predict(problem.to_si(p)) - data

    sol = least_squares(
        resid,
        p0,
        bounds=(problem.lower, problem.upper),
        x_scale="jac",
        max_nfev=max_nfev,
        diff_step=1e-6,
    )
    p = sol.x
    n, m = data.size, p.size
    s2 = 2.0 * sol.cost / max(n - m, 1)
    J = sol.jac
    # directions the data do not determine (singular values below 1e-8 of the largest)
    # leave the parameters that move along them unidentified: no standard error
    _, sv, Vt = np.linalg.svd(J, full_matrices=False)
    null = sv <= 1e-8 * (sv[0] if sv.size and sv[0] > 0 else 1.0)
    cov_p = s2 * np.linalg.pinv(J.T @ J, rcond=1e-16)
    loose = np.zeros(m, dtype=bool)
    if np.any(null):
        loose = np.any(np.abs(Vt[null]) > 1e-3, axis=0)
    # Jacobian of the transform to SI by central differences (no model evaluations)
    G = np.empty((m, m))
    for j in range(m):
        h = 1e-6 * max(1.0, abs(p[j]))
        e = np.zeros(m)
        e[j] = h
        G[:, j] = (problem.to_si(p + e) - problem.to_si(p - e)) / (2 * h)
    cov = G @ cov_p @ G.T
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    span = problem.upper - problem.lower
    tol = 1e-6 * np.where(np.isfinite(span), span, np.maximum(np.abs(p), 1.0))
    bound = (p - problem.lower <= tol) | (problem.upper - p <= tol)
    si = problem.to_si(p)
    values = {k: float(v) for k, v in zip(problem.names, si, strict=True)}
    # an SI value built from unidentified coordinates is unidentified too
    loose_si = np.abs(G[:, loose]).sum(axis=1) > 0 if np.any(loose) else np.zeros(m, bool)
    errors = {
        k: (math.inf if bad else float(v))
        for k, v, bad in zip(problem.names, se, loose_si, strict=True)
    }
    at_bound = tuple(k for k, b in zip(problem.names, bound, strict=True) if b)
    rms = math.sqrt(2.0 * sol.cost / n)
    return values, errors, at_bound, rms, bool(sol.success), si


def _scales(est: FrictionEstimate, idim: IDIMResult) -> dict[str, float]:
    """Magnitudes for starting points and bounds, from the data."""
    v = est.velocity_smoothed
    vmax = float(np.abs(v).max()) or 1.0
    tuning = est.tuning
    q = 0.0 if tuning is None else tuning.resolution
    res = max(q, math.sqrt(est.config.R), 1e-12)
    span = float(np.ptp(est.log.position)) or 1.0
    fc = max(idim.values["coulomb_force_n"], 1e-6 * float(np.abs(est.applied_force).max()), 1e-12)
    return {"vmax": vmax, "res": res, "span": span, "fc": fc}


def _static_samples(est: FrictionEstimate) -> np.ndarray:
    v = est.velocity_smoothed
    idx = np.flatnonzero(np.abs(v) > 3.0 * est.velocity_smoothed_std)
    if idx.size > MAX_FIT_SAMPLES:
        idx = idx[:: math.ceil(idx.size / MAX_FIT_SAMPLES)]
    return idx


def fit_stribeck(est: FrictionEstimate, idim: IDIMResult, *, max_nfev: int = 400) -> FitResult:
    """Fit the Stribeck curve with viscous friction and an offset to the smoothed
    friction versus the smoothed velocity.

    Parameters
    ----------
    est : FrictionEstimate
        Observer and smoother over the log.
    idim : IDIMResult
        Starting point (Fc, Fv, offset).
    max_nfev : int
        Budget of residual evaluations.

    Returns
    -------
    FitResult
        ``coulomb_force_n``, ``static_force_n``, ``stribeck_velocity_m_s``,
        ``stribeck_exponent``, ``viscous_n_s_per_m``, ``offset_n``.
    """
    sc = _scales(est, idim)
    idx = _static_samples(est)
    if idx.size < 10:
        raise ValueError("fewer than 10 samples move clearly; the Stribeck curve cannot be fitted")
    v = est.velocity_smoothed[idx]
    data = est.friction_smoothed[idx]
    names = (
        "coulomb_force_n",
        "static_force_n",
        "stribeck_velocity_m_s",
        "stribeck_exponent",
        "viscous_n_s_per_m",
        "offset_n",
    )
    fscale = max(float(np.abs(data).max()), sc["fc"])
    vmin = max(slowest_resolved_speed(est), 1e-9 * sc["vmax"])

    # fit coordinates: Fc, Fs - Fc, log10 vs, delta, sigma2, offset
    def to_si(p):
        return np.array([p[0], p[0] + p[1], 10.0 ** p[2], p[3], p[4], p[5]])

    def predict(th):
        Fc, Fs, vs, delta, s2, off = th
        g = Fc + (Fs - Fc) * np.exp(-(np.abs(v / vs) ** delta))
        return np.sign(v) * g + s2 * v + off

    p0 = np.array(
        [
            sc["fc"],
            0.2 * sc["fc"],
            math.log10(max(0.05 * sc["vmax"], vmin)),
            1.0,
            max(idim.values["viscous_n_s_per_m"], 0.0),
            idim.values["offset_n"],
        ]
    )
    lower = np.array([1e-9 * fscale, 0.0, math.log10(vmin), 0.2, 0.0, -fscale])
    upper = np.array(
        [fscale, fscale, math.log10(sc["vmax"]), 5.0, 10 * fscale / sc["vmax"], fscale]
    )
    prob = _Problem(names, p0, lower, upper, to_si, predict)
    values, errors, at_bound, rms, ok, si = _solve(prob, data, max_nfev)
    model = Stribeck(
        coulomb_force=values["coulomb_force_n"],
        static_force=max(values["static_force_n"], values["coulomb_force_n"]),
        stribeck_velocity=values["stribeck_velocity_m_s"],
        stribeck_exponent=values["stribeck_exponent"],
        viscous_coefficient=values["viscous_n_s_per_m"],
    )
    return FitResult(
        name="stribeck",
        friction=model,
        offset=values["offset_n"],
        values=values,
        std_errors=errors,
        rms_residual=rms,
        n_samples=int(idx.size),
        method="least squares on the smoothed friction vs smoothed velocity (|v| > 3 std)",
        at_bound=at_bound,
        success=ok,
        velocity=v,
        data=data,
        model=predict(si),
    )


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
    dt = est.log.period

    def predict(th):
        try:
            model = build(th)
        except ValueError:  # a trial point outside a model's own validity: penalise
            return np.full(data.size, 1e6 * float(np.abs(data).max() + 1.0))
        return response(model, v, dt) + th[-1]

    prob = _Problem(
        names, np.asarray(p0, float), np.asarray(lower), np.asarray(upper), to_si, predict
    )
    values, errors, at_bound, rms, ok, si = _solve(prob, data, max_nfev)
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
