"""The default tuning of the friction observer, derived from a measured log.

:func:`tune_observer` sets ``R`` from the position's quantisation and noise and ``Q_F`` (the
friction random walk) by maximum likelihood of the filter's innovations over the log; the
rule is documented there and in ``docs/validation.md``. :func:`observer_for_log` builds the
observer with the broad prior of the log's first samples, for the tuning and for
:func:`~nanostage.identify.estimate.estimate`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validate as check
from ..compensators.config import ObserverConfig
from ..compensators.kalman import KalmanFrictionObserver
from ..io import Log
from ._log_stats import position_noise_std, position_resolution
from .smoother import kalman_filter

# search range of the friction random-walk variance, relative to the drive-force variance
_QF_RANGE = (1e-10, 1e2)
# innovations of the start-up left out of the likelihood: with the broad prior the first
# few samples pin down x, v and F, and their innovations measure the prior, not the model
STARTUP_SAMPLES = 10


@dataclass(frozen=True)
class ObserverTuning:
    """A tuning derived from a log by :func:`tune_observer`, with how it was found.

    Parameters
    ----------
    config : ObserverConfig
        ``Q = diag(0, 0, Q_F, 0)`` and ``R``.
    resolution : float
        Detected position quantisation step ``q`` (m); 0 if the position is not
        quantised.
    noise_std : float
        Position noise estimated from fourth differences (m).
    friction_rate_std : float
        ``sqrt(Q_F) / T``: the standard deviation of the friction's rate of change the
        maximum-likelihood fit found (N/s).
    log_likelihood : float
        Log-likelihood of the innovations at the chosen ``Q_F`` (nats).
    at_bound : bool
        True if the likelihood was largest at an end of the search range (the tuning is
        then a limit, not a maximum).
    """

    config: ObserverConfig
    resolution: float
    noise_std: float
    friction_rate_std: float
    log_likelihood: float
    at_bound: bool

    def to_dict(self) -> dict[str, Any]:
        """The tuning and its derivation as plain values (for JSON reports).

        Returns
        -------
        dict
            ``Q``, ``R`` and the quantities they were derived from.
        """
        return {
            "Q": list(self.config.Q),
            "R_m2": self.config.R,
            "rule": "R = max(q^2/12, sigma_noise^2); Q = diag(0, 0, Q_F, 0), Q_F by maximum "
            "likelihood of the innovations",
            "position_resolution_m": self.resolution,
            "position_noise_std_m": self.noise_std,
            "friction_rate_std_n_per_s": self.friction_rate_std,
            "log_likelihood": self.log_likelihood,
            "q_f_at_search_bound": self.at_bound,
        }


def position_scale(position: np.ndarray) -> float:
    """The position's magnitude ``max(|x|)``, at least 1 nm (m): the scale of R's floor."""
    return max(float(np.max(np.abs(position))), 1e-9)


def _prior(log: Log, force_constant: float, R: float) -> tuple[np.ndarray, np.ndarray]:
    """Broad initial state one period before the first sample (the filter predicts to
    sample 0 before its first update): ``x0 = [z0 - T v0, v0, 0, 0]`` with ``v0 = (z1 -
    z0)/T``, ``P0 = diag(R + (T sv)^2, sv^2, sF^2, 0)`` with ``sv`` the largest speed and
    ``sF`` the largest drive force of the log."""
    z = log.position
    T = log.period
    sv = float(np.max(np.abs(np.diff(z)))) / T
    sF = float(np.max(np.abs(log.drive))) * force_constant
    # a log without motion: one position scale per period (the scale of R's floor in
    # tune_observer), so that R / P0[0, 0] stays far above eps^2; 1 m/s there made the
    # covariance update lose its positivity on a still, nanometre-scale log
    sv = sv if sv > 0 else position_scale(z) / T
    sF = sF if sF > 0 else 1.0
    v0 = (z[1] - z[0]) / T
    return np.array([z[0] - T * v0, v0, 0.0, 0.0]), np.diag([R + (T * sv) ** 2, sv**2, sF**2, 0.0])


def observer_for_log(
    log: Log, mass: float, force_constant: float, config: ObserverConfig
) -> KalmanFrictionObserver:
    """The friction observer of ``config`` with a broad prior fitted to the log's start.

    The initial state is the one :func:`tune_observer` documents; with a friction rate
    that may vary (``Q[3] > 0``) its prior lets the rate change by the largest drive force
    over the log's length.

    Parameters
    ----------
    log : Log
        The measured log.
    mass : float
        Moving mass (kg).
    force_constant : float
        Force per unit of the log's drive input (N/A; 1 for a force log).
    config : ObserverConfig
        ``Q`` and ``R`` of the observer.

    Returns
    -------
    KalmanFrictionObserver
        The observer, its ``x0`` and ``P0`` set from the log.
    """
    obs = config.build(mass, force_constant, log.period)
    x0, P0 = _prior(log, force_constant, config.R)
    if config.Q[3] > 0:
        # a friction rate that may vary: let its prior follow sF over the log's length
        P0[3, 3] = P0[2, 2] / (log.period * log.n_samples) ** 2
    return dataclasses.replace(obs, x0=x0, P0=P0)


def tune_observer(log: Log, mass: float, force_constant: float = 1.0) -> ObserverTuning:
    """A default observer tuning derived from the log (the rule of ``docs/validation.md``).

    - ``R = max(q^2 / 12, s^2)``: the variance of the encoder quantisation (step ``q``
      from :func:`position_resolution`) or of white position noise (``s`` from
      :func:`position_noise_std`), whichever is larger.
    - ``Q = diag(0, 0, Q_F, 0)``: the mass dynamics are taken as exact and every force
      the drive does not explain is friction, modelled as a random walk with per-step
      variance ``Q_F`` (``dF/dt`` stays 0).
    - ``Q_F`` maximises the Gaussian likelihood of the innovations of the filter over the
      log (a coarse scan, then a bounded Brent search on ``log10 Q_F`` over
      ``[1e-10, 1e2]`` times the variance of the drive force): the friction variability
      the data support, with the position noise fixed by the sensor. The first 10
      innovations are left out: with the broad prior they measure the prior, not the
      model.

    The initial state (one period before the first sample) is ``[z_0 - T v_0, v_0, 0,
    0]`` with ``v_0 = (z_1 - z_0)/T`` and standard deviations ``sqrt(R + (T s_v)^2)``,
    ``s_v`` (the largest speed) and the largest drive force of the log.

    Parameters
    ----------
    log : Log
        The measured log.
    mass : float
        Moving mass (kg), > 0.
    force_constant : float
        Force per unit of the log's drive input (N/A; 1 for a force log), > 0.

    Returns
    -------
    ObserverTuning
        The configuration and its derivation.

    References
    ----------
    .. [1] R. H. Shumway, D. S. Stoffer, "Time Series Analysis and Its Applications",
       4th ed., Springer, 2017, section 6.3 (maximum likelihood from the innovations).
    """
    from scipy.optimize import minimize_scalar

    mass = check.positive("mass", mass, "kg")
    force_constant = check.positive("force_constant", force_constant, "N/A")
    q = position_resolution(log.position)
    s = position_noise_std(log.position)
    floor = (1e3 * np.finfo(float).eps * position_scale(log.position)) ** 2
    R = max(q * q / 12.0, s * s, floor)
    force = log.drive * force_constant
    scale = float(np.var(force)) or float(np.max(np.abs(force))) ** 2 or 1.0
    lo, hi = (math.log10(scale * f) for f in _QF_RANGE)
    skip = min(STARTUP_SAMPLES, log.n_samples // 2)

    def nll(log_qf: float) -> float:
        cfg = ObserverConfig(Q=(0.0, 0.0, 10.0**log_qf, 0.0), R=R)
        res = kalman_filter(
            observer_for_log(log, mass, force_constant, cfg), log.drive, log.position
        )
        return -res.log_likelihood(skip=skip)

    # a coarse scan first (the likelihood can be flat far from its peak), then Brent
    grid = np.linspace(lo, hi, 13)
    values = [nll(g) for g in grid]
    i = int(np.argmin(values))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    opt = minimize_scalar(nll, bounds=(a, b), method="bounded", options={"xatol": 1e-3})
    best = float(opt.x) if opt.fun <= values[i] else float(grid[i])
    fun = min(float(opt.fun), values[i])
    at_bound = best - lo < 0.05 or hi - best < 0.05
    qf = 10.0**best
    return ObserverTuning(
        config=ObserverConfig(Q=(0.0, 0.0, qf, 0.0), R=R),
        resolution=q,
        noise_std=s,
        friction_rate_std=math.sqrt(qf) / log.period,
        log_likelihood=-fun,
        at_bound=at_bound,
    )
