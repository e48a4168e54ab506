"""Rauch-Tung-Striebel smoother of the friction observer's model (offline, fixed interval).

The forward pass is the observer's own compiled step
(:func:`nanostage.compensators._kernels.kalman.kf_step`, the one the closed loop runs),
storing the posterior ``x_k|k``, ``P_k|k`` of every sample. The backward pass is the RTS
recursion [1]_ on the same scaled model:

``x-_{k+1} = F x_k|k + B u_k``, ``P-_{k+1} = F P_k|k F' + Q``,
``C_k = P_k|k F' (P-_{k+1})^-1``,
``x_k|N = x_k|k + C_k (x_{k+1}|N - x-_{k+1})``,
``P_k|N = P_k|k + C_k (P_{k+1}|N - P-_{k+1}) C_k'``.

``C_k`` is found from ``P-_{k+1} C_k' = F P_k|k`` by a Cholesky solve of the 4x4 prior
after Jacobi scaling (its diagonal made 1), so covariances that span many decades are
solved as well conditioned as their correlation matrix allows. A state whose prior variance
is zero (a process noise of zero on a state that was known exactly) gets no correction,
the pseudo-inverse limit. The smoother runs offline only, so it sits with identification
and its kernels here, beside their wrapper; the observer's ``_kernels`` module is the
closed loop's.

References
----------
.. [1] H. E. Rauch, F. Tung, C. T. Striebel, "Maximum likelihood estimates of linear
   dynamic systems", AIAA J. 3(8), 1445-1450, 1965.
.. [2] S. Särkkä, "Bayesian Filtering and Smoothing", Cambridge University Press, 2013,
   section 8.2 (the RTS smoother in the form used here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .. import _validate as check
from ..compensators._kernels.kalman import NX, V, kf_step, measurement_variance
from ..compensators.kalman import KalmanFrictionObserver

# a pivot below this share of its (unit) diagonal is a direction with no variance
_PIVOT_FLOOR = 1e-13


# -- compiled kernels ------------------------------------------------------------------
@njit(cache=True)
def forward_pass(Fm, Bm, Qm, r, rs, d, x, P, u_prev, z, xf, Pf, innov, s_innov):
    """The observer's filter over a log (scaled units), storing every posterior.

    For each ``k``: predict with ``u_prev[k]``, update with ``z[k]`` (``kf_step``);
    ``xf[k]``, ``Pf[k]`` the posterior, ``innov[k]`` the innovation and ``s_innov[k]``
    its variance ``S_k = (F P F')_00 + Q_00 + R_k``.
    """
    tmp = np.empty((NX, NX))
    for k in range(z.size):
        # S_k = H (F P F' + Q) H' + R_k with H = e0, from the previous posterior
        p00 = Qm[0, 0]
        for i in range(NX):
            acc = 0.0
            for j in range(NX):
                acc += P[i, j] * Fm[0, j]
            p00 += Fm[0, i] * acc
        v_pred = Bm[V] * u_prev[k]
        for j in range(NX):
            v_pred += Fm[V, j] * x[j]
        s_innov[k] = p00 + measurement_variance(r, rs, v_pred * d[V])
        innov[k] = kf_step(Fm, Bm, Qm, r, rs, d, x, P, u_prev[k], z[k], tmp)
        for i in range(NX):
            xf[k, i] = x[i]
            for j in range(NX):
                Pf[k, i, j] = P[i, j]


@njit(cache=True)
def spd_solve(A, Bm, out):
    """``out = A^+ Bm`` for a symmetric positive semi-definite 4x4 ``A`` and a 4x4 ``Bm``.

    Jacobi scaling ``A = D C D`` (``D = sqrt(diag A)``), Cholesky ``C = L L'`` with pivots
    below ``_PIVOT_FLOOR`` dropped (those directions carry no variance: their rows of the
    result are set to 0), then ``out = D^-1 L'^-1 L^-1 D^-1 Bm``.
    """
    n = NX
    s = np.empty(n)
    for i in range(n):
        s[i] = np.sqrt(A[i, i]) if A[i, i] > 0.0 else 0.0
    L = np.zeros((n, n))
    keep = np.ones(n)
    for j in range(n):
        if s[j] == 0.0:
            keep[j] = 0.0
            continue
        acc = 1.0
        for k in range(j):
            acc -= L[j, k] * L[j, k]
        if acc <= _PIVOT_FLOOR:
            keep[j] = 0.0
            continue
        L[j, j] = np.sqrt(acc)
        for i in range(j + 1, n):
            if s[i] == 0.0:
                continue
            acc = A[i, j] / (s[i] * s[j])
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / L[j, j]
    for c in range(n):
        # y = L^-1 D^-1 b (forward), then w = L'^-1 y (backward); dropped pivots give 0
        y = np.zeros(n)
        for i in range(n):
            if keep[i] == 0.0:
                continue
            acc = Bm[i, c] / s[i]
            for k in range(i):
                acc -= L[i, k] * y[k]
            y[i] = acc / L[i, i]
        for i in range(n - 1, -1, -1):
            if keep[i] == 0.0:
                out[i, c] = 0.0
                continue
            acc = y[i]
            for k in range(i + 1, n):
                acc -= L[k, i] * out[k, c] * s[k]
            out[i, c] = acc / L[i, i] / s[i]


@njit(cache=True)
def backward_pass(Fm, Bm, Qm, u_prev, xf, Pf, xs, Ps):
    """RTS backward recursion (scaled units) from the stored posteriors into ``xs``,
    ``Ps``; ``u_prev[k + 1]`` is the input that drives ``k -> k + 1``."""
    n = xf.shape[0]
    FP = np.empty((NX, NX))
    Pp = np.empty((NX, NX))
    Ct = np.empty((NX, NX))
    dP = np.empty((NX, NX))
    CdP = np.empty((NX, NX))
    xp = np.empty(NX)
    for i in range(NX):
        xs[n - 1, i] = xf[n - 1, i]
        for j in range(NX):
            Ps[n - 1, i, j] = Pf[n - 1, i, j]
    for k in range(n - 2, -1, -1):
        # x- = F x + B u ; FP = F P ; P- = FP F' + Q
        for i in range(NX):
            acc = Bm[i] * u_prev[k + 1]
            for j in range(NX):
                acc += Fm[i, j] * xf[k, j]
            xp[i] = acc
            for j in range(NX):
                acc = 0.0
                for m in range(NX):
                    acc += Fm[i, m] * Pf[k, m, j]
                FP[i, j] = acc
        for i in range(NX):
            for j in range(i, NX):
                acc = Qm[i, j]
                for m in range(NX):
                    acc += FP[i, m] * Fm[j, m]
                Pp[i, j] = acc
                Pp[j, i] = acc
        # C' = (P-)^-1 F P  (C = P F' (P-)^-1, P and P- symmetric)
        spd_solve(Pp, FP, Ct)
        # x_s = x + C (x_s+ - x-)
        for i in range(NX):
            acc = xf[k, i]
            for j in range(NX):
                acc += Ct[j, i] * (xs[k + 1, j] - xp[j])
            xs[k, i] = acc
        # P_s = P + C (P_s+ - P-) C'
        for i in range(NX):
            for j in range(NX):
                dP[i, j] = Ps[k + 1, i, j] - Pp[i, j]
        for i in range(NX):
            for j in range(NX):
                acc = 0.0
                for m in range(NX):
                    acc += Ct[m, i] * dP[m, j]
                CdP[i, j] = acc
        for i in range(NX):
            for j in range(i, NX):
                acc = Pf[k, i, j]
                for m in range(NX):
                    acc += CdP[i, m] * Ct[m, j]
                Ps[k, i, j] = acc
                Ps[k, j, i] = acc


# -- public API ------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SmootherResult:
    """Filtered and smoothed estimates of ``[x, v, F, dF/dt]`` over a log (SI units).

    Parameters
    ----------
    filtered : numpy.ndarray
        ``(N, 4)`` filter posteriors ``x_k|k`` (m, m/s, N, N/s): exactly what
        :meth:`KalmanFrictionObserver.run` returns.
    smoothed : numpy.ndarray
        ``(N, 4)`` RTS estimates ``x_k|N`` given the whole log.
    filtered_std : numpy.ndarray
        ``(N, 4)`` standard deviations ``sqrt(diag P_k|k)``.
    smoothed_std : numpy.ndarray
        ``(N, 4)`` standard deviations ``sqrt(diag P_k|N)``.
    innovation : numpy.ndarray
        ``(N,)`` innovations ``z_k - H x-_k`` (m).
    innovation_variance : numpy.ndarray
        ``(N,)`` their predicted variances ``S_k`` (m^2).
    """

    filtered: np.ndarray
    smoothed: np.ndarray
    filtered_std: np.ndarray
    smoothed_std: np.ndarray
    innovation: np.ndarray
    innovation_variance: np.ndarray

    def log_likelihood(self, skip: int = 0) -> float:
        """Gaussian log-likelihood of the innovations, ``-1/2 sum(ln 2 pi S + y^2 / S)``.

        Parameters
        ----------
        skip : int
            Leading samples left out (the start-up from the prior), >= 0.

        Returns
        -------
        float
            The log-likelihood of the position samples under the model (nats).
        """
        skip = check.integer("skip", skip, 0, self.innovation.size - 1)
        y = self.innovation[skip:]
        S = self.innovation_variance[skip:]
        return float(-0.5 * np.sum(np.log(2 * np.pi * S) + y * y / S))


def _run(observer, current, position, smooth):
    if not isinstance(observer, KalmanFrictionObserver):
        raise ValueError(
            f"observer must be a KalmanFrictionObserver, got {type(observer).__name__}"
        )
    u = check.array_1d("current", current)
    z = check.array_1d("position", position)
    if u.size != z.size:
        raise ValueError(f"position must have the length of current ({u.size}), got {z.size}")
    Fs, Bs, Qs, r, d = observer.packed()
    x, P = observer.init()
    x = x / d
    P = P / np.outer(d, d)
    # sample k: predict with the input of the previous period (0 before the log)
    u_prev = np.concatenate(([0.0], u[:-1]))
    n = z.size
    xf = np.empty((n, NX))
    Pf = np.empty((n, NX, NX))
    innov = np.empty(n)
    s_innov = np.empty(n)
    rs = observer.r_schedule.initial_state()
    forward_pass(Fs, Bs, Qs, r, rs, d, x, P, u_prev, z / d[0], xf, Pf, innov, s_innov)
    if smooth:
        xs = np.empty_like(xf)
        Ps = np.empty_like(Pf)
        backward_pass(Fs, Bs, Qs, u_prev, xf, Pf, xs, Ps)
    else:
        xs, Ps = xf, Pf
    std_f = np.sqrt(np.maximum(np.diagonal(Pf, axis1=1, axis2=2), 0.0)) * d
    std_s = np.sqrt(np.maximum(np.diagonal(Ps, axis1=1, axis2=2), 0.0)) * d
    return SmootherResult(
        filtered=xf * d,
        smoothed=xs * d,
        filtered_std=std_f,
        smoothed_std=std_s,
        innovation=innov * d[0],
        innovation_variance=s_innov * d[0] ** 2,
    )


def rts_smoother(
    observer: KalmanFrictionObserver, current: np.ndarray, position: np.ndarray
) -> SmootherResult:
    """Filter a log with ``observer`` and smooth it with the RTS recursion.

    Sample ``k`` is processed as in :meth:`KalmanFrictionObserver.run`: predict with
    ``current[k - 1]`` (0 for ``k = 0``), then update with ``position[k]``. The smoother
    then runs backwards over the same scaled model (see the module docstring).

    Parameters
    ----------
    observer : KalmanFrictionObserver
        Model, tuning and initial state; a constant or velocity-scaled ``R`` (the
        backward pass does not involve ``R``).
    current : array_like
        Input per sample (A; N when the observer's force constant is 1), 1-D.
    position : array_like
        Position samples (m), same length.

    Returns
    -------
    SmootherResult
        Filtered and smoothed estimates with their standard deviations.

    References
    ----------
    .. [1] H. E. Rauch, F. Tung, C. T. Striebel, "Maximum likelihood estimates of linear
       dynamic systems", AIAA J. 3(8), 1445-1450, 1965.

    Examples
    --------
    >>> import numpy as np
    >>> from nanostage.compensators import KalmanFrictionObserver
    >>> from nanostage.identify.smoother import rts_smoother
    >>> obs = KalmanFrictionObserver(1.0, 1.0, 1e-3, Q=[0, 0, 1e-2, 1e-6], R=1e-12)
    >>> res = rts_smoother(obs, np.zeros(50), np.zeros(50))
    >>> res.smoothed.shape
    (50, 4)
    """
    return _run(observer, current, position, smooth=True)


def kalman_filter(
    observer: KalmanFrictionObserver, current: np.ndarray, position: np.ndarray
) -> SmootherResult:
    """The forward pass of :func:`rts_smoother` alone (``smoothed`` is ``filtered``).

    Parameters
    ----------
    observer : KalmanFrictionObserver
        Model, tuning and initial state.
    current : array_like
        Input per sample (A; N when the force constant is 1), 1-D.
    position : array_like
        Position samples (m), same length.

    Returns
    -------
    SmootherResult
        The filter's estimates, with innovation variances for the likelihood.
    """
    return _run(observer, current, position, smooth=False)
