"""One definition of observer bandwidth for every linear compensator, and the matching of
a design parameter to a target bandwidth.

Observer bandwidth: the -3 dB frequency of the discrete transfer ``F_d -> F_hat`` from a
force disturbance ``F_d`` (held over each control period, entering the nominal plant as
friction does, ``m dv/dt = k_A i - F_d``) to the compensator's estimate ``F_hat``, with
the nominal plant ``1 / (m s^2)`` zero-order-hold sampled at the control period, the
position sampled without delay or noise and the command held at zero. It is the lowest
frequency where ``|F_hat / F_d|`` falls below ``1 / sqrt(2)``; every observer here has
``F_hat / F_d -> 1`` at low frequency.

A linear compensator offers ``observer_matrices()``: ``(A, b_u, b_y, c)`` of
``o_k = A o_{k-1} + b_u u_{k-1} + b_y y_k``, ``F_hat_k = c o_k``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: frequency grid of the -3 dB search, as fractions of the Nyquist rate
_GRID = np.geomspace(1e-6, 0.999, 1200)


def disturbance_response(
    matrices: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    mass: float,
    period: float,
    frequency_hz: np.ndarray,
) -> np.ndarray:
    """Complex ``F_hat / F_d`` at ``frequency_hz`` (see the module docstring).

    Parameters
    ----------
    matrices : tuple of numpy.ndarray
        ``(A, b_u, b_y, c)`` of the observer.
    mass : float
        Nominal mass (kg).
    period : float
        Control period (s).
    frequency_hz : array_like
        Frequencies (Hz), in (0, Nyquist).

    Returns
    -------
    numpy.ndarray
        The complex response, one per frequency.
    """
    A, _, b_y, c = (np.asarray(m, dtype=np.float64) for m in matrices)
    n = A.shape[0]
    T = period
    z = np.exp(2j * np.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=np.float64)) * T)
    # plant p_k = Phi p_{k-1} - Gamma F_d,k-1, y_k = p_k[0]:
    # y / F_d = -[1 0] (zI - Phi)^-1 Gamma = -(T^2 / 2m) (z + 1) / (z - 1)^2
    plant = -(T * T / (2 * mass)) * (z + 1) / (z - 1) ** 2
    # observer F_hat / y = z c (zI - A)^-1 b_y, one solve per frequency
    M = z[:, None, None] * np.eye(n) - A[None, :, :]
    obs = z * (
        np.linalg.solve(M, np.broadcast_to(b_y.astype(complex), (z.size, n))[..., None])[..., 0] @ c
    )
    return obs * plant


def bandwidth_hz(
    matrices: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], mass: float, period: float
) -> float:
    """Observer bandwidth (Hz): the -3 dB frequency of ``F_d -> F_hat``.

    Parameters
    ----------
    matrices : tuple of numpy.ndarray
        ``(A, b_u, b_y, c)`` of the observer.
    mass : float
        Nominal mass (kg).
    period : float
        Control period (s).

    Returns
    -------
    float
        The lowest frequency where ``|F_hat / F_d| < 1 / sqrt(2)`` (Hz); the Nyquist rate
        if it never falls that low.
    """
    from scipy.optimize import brentq  # at call time: keeps `import nanostage` light

    nyquist = 0.5 / period
    f = _GRID * nyquist
    mag = np.abs(disturbance_response(matrices, mass, period, f))
    below = np.flatnonzero(mag < 2**-0.5)
    if below.size == 0:
        return nyquist
    j = int(below[0])
    if j == 0:
        return float(f[0])

    def gap(x: float) -> float:
        return float(np.abs(disturbance_response(matrices, mass, period, [x]))[0] - 2**-0.5)

    return float(brentq(gap, f[j - 1], f[j], xtol=1e-9 * f[j], rtol=1e-12))


def match_bandwidth(
    design: Callable[[float], tuple[np.ndarray, ...]],
    mass: float,
    period: float,
    target_hz: float,
    low: float,
    high: float,
) -> float:
    """The design parameter in ``[low, high]`` whose observer has bandwidth ``target_hz``.

    Parameters
    ----------
    design : callable
        ``parameter -> (A, b_u, b_y, c)``; the bandwidth must grow with the parameter.
    mass, period : float
        Nominal mass (kg) and control period (s).
    target_hz : float
        Bandwidth to reach (Hz).
    low, high : float
        Bracket of the parameter (> 0).

    Returns
    -------
    float
        The parameter, to a relative 1e-10 (bisection on its logarithm).
    """
    from scipy.optimize import brentq

    def gap(log_p: float) -> float:
        return bandwidth_hz(design(float(np.exp(log_p))), mass, period) - target_hz

    lo, hi = np.log(low), np.log(high)
    if gap(lo) > 0 or gap(hi) < 0:
        raise ValueError(
            f"target bandwidth {target_hz:g} Hz is outside what the design reaches between "
            f"{low:g} and {high:g}"
        )
    return float(np.exp(brentq(gap, lo, hi, xtol=1e-10)))
