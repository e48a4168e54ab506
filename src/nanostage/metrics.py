"""Tracking-error metrics.

All functions take the reference and the measured (or simulated) signal as 1-D arrays of
equal length and finite values, in any one unit.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import _validate as check


class TrackingErrors(NamedTuple):
    """The three error figures of one window (see :func:`tracking_errors`)."""

    #: NRMSE (%), eq. (8)
    nrmse_percent: float
    #: RMS error, in the inputs' unit
    rms: float
    #: peak absolute error, in the inputs' unit
    peak: float


def _pair(reference: np.ndarray, measured: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r = check.array_1d("reference", reference)
    m = check.array_1d("measured", measured)
    if r.size != m.size:
        raise ValueError(f"measured must have the length of reference ({r.size}), got {m.size}")
    return r, m


def nrmse(reference: np.ndarray, measured: np.ndarray) -> float:
    """Normalised root-mean-square error in percent, the founding paper's eq. (8).

    ``NRMSE = sqrt(mean((x_ref - x)**2) / var(x_ref)) * 100``, with the population
    variance of the reference (``mean((x_ref - mean(x_ref))**2)``) in the denominator.

    Parameters
    ----------
    reference : array_like
        Reference ``x_ref``, 1-D, not constant.
    measured : array_like
        Measured ``x``, same length.

    Returns
    -------
    float
        NRMSE (%).

    Raises
    ------
    ValueError
        If the arrays differ in length, hold non-finite values, or the reference is
        constant (zero variance).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 1000, endpoint=False)
    >>> ref = np.sin(2 * np.pi * t)
    >>> round(nrmse(ref, 0.9 * ref), 6)  # error 0.1 ref: sqrt(0.01 * 0.5 / 0.5)
    10.0
    """
    r, m = _pair(reference, measured)
    var = _variance(r)
    return _nrmse(_mse(r - m), var)


def _variance(r: np.ndarray) -> float:
    var = float(np.var(r))
    if var == 0.0:
        raise ValueError("reference must not be constant: its variance is 0")
    return var


def _mse(e: np.ndarray) -> np.floating:
    return np.mean(e**2)


def _nrmse(mse: np.floating, var: float) -> float:
    return float(np.sqrt(mse / var) * 100.0)


def rms(reference: np.ndarray, measured: np.ndarray) -> float:
    """Root-mean-square of the error ``reference - measured``, in the inputs' unit.

    Parameters
    ----------
    reference : array_like
        Reference signal, 1-D.
    measured : array_like
        Measured signal, same length.

    Returns
    -------
    float
        ``sqrt(mean((reference - measured)**2))``.

    Examples
    --------
    >>> rms([0.0, 0.0], [3.0, -3.0])
    3.0
    """
    r, m = _pair(reference, measured)
    return float(np.sqrt(_mse(r - m)))


def peak(reference: np.ndarray, measured: np.ndarray) -> float:
    """Largest absolute error ``max |reference - measured|``, in the inputs' unit.

    Parameters
    ----------
    reference : array_like
        Reference signal, 1-D.
    measured : array_like
        Measured signal, same length.

    Returns
    -------
    float
        The peak absolute error.

    Examples
    --------
    >>> peak([0.0, 1.0], [0.5, -1.0])
    2.0
    """
    r, m = _pair(reference, measured)
    return float(np.max(np.abs(r - m)))


def tracking_errors(reference: np.ndarray, measured: np.ndarray) -> TrackingErrors:
    """:func:`nrmse`, :func:`rms` and :func:`peak` of one pair, from one error signal.

    The same operations in the same order as the three functions, so each figure equals
    its function's to the bit; the validation and the error are computed once instead of
    three times (a sweep evaluates every run this way).

    Parameters
    ----------
    reference : array_like
        Reference signal, 1-D.
    measured : array_like
        Measured signal, same length.

    Returns
    -------
    TrackingErrors
        ``nrmse_percent``, ``rms`` and ``peak``.

    Raises
    ------
    ValueError
        As :func:`nrmse`.

    Examples
    --------
    >>> tracking_errors([0.0, 2.0], [0.0, 1.0])
    TrackingErrors(nrmse_percent=70.71067811865476, rms=0.7071067811865476, peak=1.0)
    """
    r, m = _pair(reference, measured)
    var = _variance(r)
    e = r - m
    mse = _mse(e)
    return TrackingErrors(_nrmse(mse, var), float(np.sqrt(mse)), float(np.max(np.abs(e))))
