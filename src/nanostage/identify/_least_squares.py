"""The bounded least squares with uncertainty that every nonlinear friction fit uses.

A fit is a :class:`FitProblem` (names, start, bounds, the transform from the fit
coordinates to SI values and the model); :func:`solve` runs a bounded
``scipy.optimize.least_squares`` (trust-region reflective) on well-scaled parameters
(logarithms of velocities, stiffnesses and distances) and reports SI values.

Uncertainty: ``cov = s^2 (J'J)^-1`` with ``J`` the Jacobian at the solution and
``s^2 = |r|^2 / (n - p)``, carried to the SI parameters by the Jacobian of the transform.
It assumes independent residuals; the residuals of a smoothed friction are correlated over
the observer's time constant, so the standard errors are optimistic (lower bounds).
A parameter that ends on a bound is listed in ``at_bound``; its standard error is then
not meaningful.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FitProblem:
    """A bounded least-squares problem in well-scaled fit coordinates.

    Parameters
    ----------
    names : tuple of str
        SI parameter names (unit in the name).
    p0, lower, upper : numpy.ndarray
        Initial point and bounds in the fit coordinates.
    to_si : callable
        Fit coordinates to SI values.
    predict : callable
        SI values to the model at the data samples.
    """

    names: tuple[str, ...]  # SI parameter names
    p0: np.ndarray  # initial point in the fit coordinates
    lower: np.ndarray
    upper: np.ndarray
    to_si: Callable[[np.ndarray], np.ndarray]  # fit coordinates -> SI values
    predict: Callable[[np.ndarray], np.ndarray]  # SI values -> model at the data samples


def solve(problem: FitProblem, data: np.ndarray, max_nfev: int):
    """Solve ``problem`` against ``data`` by ``scipy.optimize.least_squares`` (TRF).

    Parameters
    ----------
    problem : FitProblem
        Parameters, bounds and model.
    data : numpy.ndarray
        The samples the model is fitted to.
    max_nfev : int
        Budget of residual evaluations.

    Returns
    -------
    values : dict of str to float
        SI parameters.
    errors : dict of str to float
        Their standard errors (``inf`` where the data do not determine them).
    at_bound : tuple of str
        Parameters that ended on a bound.
    rms : float
        RMS residual.
    success : bool
        The optimiser's convergence flag.
    si : numpy.ndarray
        The SI values in the order of ``names``.
    """
    from scipy.optimize import least_squares
    from threadpoolctl import threadpool_limits

    # one BLAS thread: the solver's SVD of a tall, narrow Jacobian (samples x parameters)
    # gains nothing from threads, and on a busy machine OpenBLAS's spinning threads made
    # each one 20x slower (50 ms against 2.5 ms for 12,420 x 8, benchmarks/bench_commands.py)
    with threadpool_limits(limits=1, user_api="blas"):
        return _solve(problem, data, max_nfev, least_squares)


def _solve(problem: FitProblem, data: np.ndarray, max_nfev: int, least_squares):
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
