"""Fit of the Stribeck curve to an estimated friction force.

The data are the RTS-smoothed velocity and friction of a
:class:`~nanostage.identify.estimate.FrictionEstimate` (the observer's lag removed):
``F = sgn(v) (Fc + (Fs - Fc) exp(-|v/vs|^delta)) + sigma2 v + offset`` on the samples
whose speed exceeds 3 standard deviations of the smoothed velocity (the sign of ``v`` is
known there), by the bounded least squares of :mod:`nanostage.identify._least_squares`
(uncertainty and its limits described there).

References
----------
.. [1] B. Armstrong-Helouvry, P. Dupont, C. Canudas de Wit, Automatica 30(7), 1994.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..friction import Stribeck
from ._least_squares import FitProblem, solve
from .fit_result import FitResult

if TYPE_CHECKING:  # pragma: no cover
    from .estimate import FrictionEstimate
    from .idim import IDIMResult

MAX_FIT_SAMPLES = 6000  # residual samples of the static fit (thinned evenly beyond this)


def slowest_resolved_speed(est: FrictionEstimate) -> float:
    """Three times the median standard deviation of the smoothed velocity (m/s): below it
    the sign of the velocity, and so any Stribeck effect, is not resolved by the data."""
    return 3.0 * float(np.median(est.velocity_smoothed_std))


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
    prob = FitProblem(names, p0, lower, upper, to_si, predict)
    values, errors, at_bound, rms, ok, si = solve(prob, data, max_nfev)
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
