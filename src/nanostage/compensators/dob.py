"""Classical disturbance observer: the nominal inverse plant behind a binomial Q-filter."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from .. import _validate as check
from . import _kernels
from .linear import LinearObserver

if TYPE_CHECKING:  # pragma: no cover
    from ..stage import Stage


@dataclass(frozen=True, eq=False)
class DisturbanceObserver(LinearObserver):
    """Disturbance observer (DOB): ``F_hat = Q(s) (k_A i - m s^2 y)``.

    The nominal inverse plant ``P_n^-1 = m s^2`` (force from position) turns the sampled
    position into the force that moved the slider; subtracting the motor force leaves the
    disturbance, the friction ``F`` of ``m dv/dt = k_A i - F``. The binomial low-pass
    ``Q(s) = 1 / (tau s + 1)^n`` of order ``n >= 3`` makes ``Q P_n^-1`` strictly proper
    (relative degree ``n - 2``) and sets the bandwidth: with the nominal plant,
    ``F_hat = Q F`` exactly, so the -3 dB frequency of ``F -> F_hat`` is
    ``sqrt(2^(1/n) - 1) / (2 pi tau)``. Ohnishi's DOB (1987) with Umeno and Hori's
    binomial Q-filters (1991).

    Discretisation: the two-input system ``[Q, -m s^2 Q]`` in observable canonical form,
    zero-order hold at the control period, evaluated one step ahead (``F_hat_k = c o_k``
    after ``o_k = A o_{k-1} + b (k_A u_{k-1}, y_k)``): the current path is then the exact
    sampled ``Q`` of the held command, the position path ``z`` times the ZOH equivalent.

    Parameters
    ----------
    mass : float
        Nominal mass ``m`` (kg), > 0.
    force_constant : float
        Nominal ``k_A`` (N/A), > 0.
    period : float
        Control period ``T`` (s), > 0.
    time_constant : float
        ``tau`` (s), > 0.
    order : int
        ``n``, 3 to 8.

    References
    ----------
    .. [1] K. Ohnishi, "A new servo method in mechatronics", Trans. Japanese Society of
       Electrical Engineers 107-D, 83-86, 1987.
    .. [2] T. Umeno, Y. Hori, "Robust speed control of DC servomotors using modern two
       degrees-of-freedom controller design", IEEE Trans. Ind. Electron. 38(5), 363-368,
       1991 (binomial Q-filters).
    """

    code: ClassVar[int] = _kernels.DOB
    kind: ClassVar[str] = "dob"

    time_constant: float
    order: int = 3

    def __post_init__(self) -> None:
        super().__post_init__()
        set_ = object.__setattr__
        set_(self, "time_constant", check.positive("time_constant", self.time_constant, "s"))
        set_(self, "order", check.integer("order", self.order, 3, 8))

    @classmethod
    def _design(cls, stage: Stage, parameter: float, order: int = 3) -> DisturbanceObserver:
        """The DOB of ``order`` with ``tau = 1 / parameter`` (rad/s) on ``stage``."""
        return cls(stage.mass, stage.force_constant, stage.control_period, 1.0 / parameter, order)

    @classmethod
    def _guess(cls, bandwidth: float, order: int = 3) -> tuple[float, float]:
        """The continuous design, ``omega_3dB = sqrt(2^(1/n) - 1) / tau``, and a decade."""
        return 2 * math.pi * bandwidth / math.sqrt(2 ** (1 / order) - 1), 10.0

    def continuous(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, c)`` of ``[Q(s), -m s^2 Q(s)]`` in observable canonical form.

        Inputs ``(k_A i, y)``, output ``F_hat``.

        Returns
        -------
        tuple of numpy.ndarray
            ``A`` (n x n), ``B`` (n x 2), ``c`` (n,).
        """
        n = self.order
        w = 1.0 / self.time_constant
        a = np.poly(np.full(n, -w)).real  # [1, a_{n-1}, ..., a_0]
        A = np.zeros((n, n))
        A[1:, :-1] = np.eye(n - 1)
        A[:, -1] = -a[::-1][:-1]
        B = np.zeros((n, 2))
        B[0, 0] = w**n  # Q = w^n / (s + w)^n
        B[2, 1] = -self.mass * w**n  # -m s^2 Q
        c = np.zeros(n)
        c[-1] = 1.0
        return A, B, c

    def observer_matrices(self) -> tuple[np.ndarray, ...]:
        """The discrete DOB as ``(A, b_u, b_y, c)`` (see :mod:`.bandwidth`).

        Returns
        -------
        tuple of numpy.ndarray
            ZOH ``A_d``, ``k_A`` times the current column, the position column, ``c``.
        """
        from scipy.linalg import expm

        A, B, c = self.continuous()
        n = self.order
        M = np.zeros((n + 2, n + 2))
        M[:n, :n] = A
        M[:n, n:] = B
        E = expm(M * self.period)
        Ad, Bd = E[:n, :n], E[:n, n:]
        return Ad, Bd[:, 0] * self.force_constant, Bd[:, 1].copy(), c
