"""The friction observer's linear model: continuous matrices, their zero-order-hold
discretisation, covariance validation and the stationary Riccati solution.

Continuous model (the founding paper's eq. 6, force constant in the input):

    dx/dt = v,  m dv/dt = k_A i - F,  dF/dt = F',  dF'/dt = w

with the friction ``F`` and its rate driven by process noise. Discretised by zero-order
hold of the current over the control period ``T``: ``[F B; 0 1] = expm([A b; 0 0] T)``.
The printed input vector of the paper lacks ``k_A`` in its position row; the exact
``B = [k_A T^2 / (2 m), k_A T / m, 0, 0]`` follows from the matrix exponential.
"""

from __future__ import annotations

import numpy as np

# doublings cover 2^100 Riccati steps, far beyond any mode float64 can resolve
_MAX_DOUBLINGS = 100


def continuous_model(mass: float, force_constant: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time ``A`` (4x4) and ``b`` (4,) of the observer's model.

    Parameters
    ----------
    mass : float
        Slider mass ``m`` (kg).
    force_constant : float
        Force constant ``k_A`` (N/A).

    Returns
    -------
    A : numpy.ndarray
        State matrix of ``d/dt [x, v, F, F'] = A [x, v, F, F'] + b i``.
    b : numpy.ndarray
        Input vector (current ``i`` in A).
    """
    A = np.zeros((4, 4))
    A[0, 1] = 1.0
    A[1, 2] = -1.0 / mass
    A[2, 3] = 1.0
    b = np.array([0.0, force_constant / mass, 0.0, 0.0])
    return A, b


def discretize(mass: float, force_constant: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation of :func:`continuous_model` by the matrix exponential.

    Parameters
    ----------
    mass : float
        Slider mass (kg).
    force_constant : float
        Force constant (N/A).
    period : float
        Sampling period ``T`` (s).

    Returns
    -------
    F : numpy.ndarray
        Transition matrix (4x4).
    B : numpy.ndarray
        Input vector (4,): ``[k_A T^2/(2m), k_A T/m, 0, 0]``.

    References
    ----------
    .. [1] C. Van Loan, "Computing integrals involving the matrix exponential", IEEE
       Trans. Autom. Control 23(3), 395-404, 1978.
    """
    from scipy.linalg import expm  # at call time: keeps `import nanostage` light

    A, b = continuous_model(mass, force_constant)
    M = np.zeros((5, 5))
    M[:4, :4] = A
    M[:4, 4] = b
    E = expm(M * period)
    return E[:4, :4].copy(), E[:4, 4].copy()


def as_covariance(name: str, value, n: int) -> np.ndarray:
    """``value`` (``n`` variances or an ``n x n`` matrix) as a read-only symmetric PSD copy."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be {n} variances or a {n}x{n} matrix, got {value!r}"
        ) from None
    if arr.ndim == 1 and arr.size == n:
        arr = np.diag(arr)
    if arr.shape != (n, n):
        raise ValueError(f"{name} must be {n} variances or a {n}x{n} matrix, got shape {arr.shape}")
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        i, j = bad[0]
        raise ValueError(
            f"{name} must hold only finite values, got {float(arr[i, j])!r} at [{i}, {j}]"
        )
    var = np.diag(arr).copy()
    if np.any(var < 0):
        i = int(np.flatnonzero(var < 0)[0])
        raise ValueError(
            f"{name} must have variances >= 0 on its diagonal, got {float(var[i])!r} at [{i}, {i}]"
        )
    # symmetric up to rounding, judged against sqrt(P_ii P_jj) (entries span ~40 decades)
    s = np.sqrt(var)
    ref = np.outer(s, s)
    asym = np.abs(arr - arr.T)
    if np.any(asym > 1e-12 * ref):
        i, j = np.unravel_index(np.argmax(asym - 1e-12 * ref), arr.shape)
        raise ValueError(
            f"{name} must be symmetric, got {name}[{i}, {j}] = {float(arr[i, j])!r} "
            f"!= {name}[{j}, {i}] = {float(arr[j, i])!r}"
        )
    arr = 0.5 * (arr + arr.T)
    # PSD test on the correlation matrix D^-1 P D^-1 (well scaled); a zero variance with a
    # non-zero covariance in its row shows up as a negative eigenvalue
    d = np.where(s > 0, s, 1.0)
    lam = float(np.linalg.eigvalsh(arr / np.outer(d, d)).min())
    if lam < -1e-9:
        raise ValueError(
            f"{name} must be positive semi-definite, got a correlation matrix with "
            f"eigenvalue {lam:.3g} < 0"
        )
    arr.setflags(write=False)
    return arr


def stationary_prior(F: np.ndarray, Q: np.ndarray, R: float, tol: float) -> np.ndarray:
    """Stationary prior covariance of the filter with ``H = e0``, by doubling.

    Solves ``P = F P F' - F P H' (H P H' + R)^-1 H P F' + Q``, the control-form DARE
    ``X = A' X (I + G X)^-1 A + Q`` with ``A = F'``, ``G = H' R^-1 H``, by the iteration
    ``A+ = A W^-1 A``, ``G+ = G + A W^-1 G A'``, ``X+ = X + A' X W^-1 A``, ``W = I + G X``
    (Chu, Fan and Lin 2005); ``X`` converges quadratically to ``P``.
    """
    n = F.shape[0]
    eye = np.eye(n)
    A = F.T.copy()
    G = np.zeros((n, n))
    G[0, 0] = 1.0 / R
    X = Q.copy()
    change = np.inf
    for _ in range(_MAX_DOUBLINGS):
        W = eye + G @ X
        WiA = np.linalg.solve(W, A)
        X_new = X + A.T @ X @ WiA
        G = G + A @ np.linalg.solve(W, G) @ A.T
        A = A @ WiA
        X_new = 0.5 * (X_new + X_new.T)
        G = 0.5 * (G + G.T)
        if not np.all(np.isfinite(X_new)):
            break
        sd = np.sqrt(np.abs(np.diag(X_new)))
        sd = np.where(sd > 0, sd, 1.0)
        change = float(np.max(np.abs(X_new - X) / np.outer(sd, sd)))
        X = X_new
        if change <= tol:
            return X
    raise ValueError(
        "Q and R admit no stationary Kalman gain: the Riccati doubling did not converge "
        f"(last relative change {change:.3g} after {_MAX_DOUBLINGS} doublings)"
    )
