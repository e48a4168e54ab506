"""Linear extended-state observer (the ADRC observer), bandwidth-parameterised."""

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


def acker_observer(phi: np.ndarray, c: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """Observer gain ``L`` placing the eigenvalues of ``phi - L c`` at ``poles``
    (Ackermann's formula on the dual system).

    ``L = p(phi) O^-1 e_n``, ``O = [c; c phi; ...; c phi^(n-1)]`` and ``p`` the
    characteristic polynomial with roots ``poles``.

    Parameters
    ----------
    phi : numpy.ndarray
        ``n x n`` matrix.
    c : numpy.ndarray
        Output row (n,).
    poles : numpy.ndarray
        The ``n`` desired eigenvalues.

    Returns
    -------
    numpy.ndarray
        ``L`` (n,).
    """
    n = phi.shape[0]
    obs = np.vstack([c @ np.linalg.matrix_power(phi, k) for k in range(n)])
    coeffs = np.poly(poles).real
    p_phi = sum(a * np.linalg.matrix_power(phi, n - k) for k, a in enumerate(coeffs))
    e_n = np.zeros(n)
    e_n[-1] = 1.0
    return p_phi @ np.linalg.solve(obs, e_n)


@dataclass(frozen=True, eq=False)
class ExtendedStateObserver(LinearObserver):
    """Linear ESO on ``[x, v, f]``, ``f = dv/dt - b0 i`` the total disturbance.

    The plant ``dv/dt = b0 i + f`` with ``b0 = k_A / m`` and ``f = -F / m`` (friction
    and any model error) is extended by ``f`` as a state; the discrete current-form
    observer (ZOH model ``Phi``, ``Gamma`` at the control period)
    ``x- = Phi x_{k-1} + Gamma u_{k-1}``, ``x_k = x- + L (y_k - x-_0)`` has error
    dynamics ``(I - L H) Phi``, whose three eigenvalues are placed at
    ``beta = exp(-omega_o T)``, the image of Gao's triple pole ``s = -omega_o`` (the
    bandwidth parameterisation, continuous gains ``3 omega_o, 3 omega_o^2,
    omega_o^3``). The friction estimate fed forward is ``F_hat = -m f_hat``, i.e. the
    ADRC law ``i = (i_0 - f_hat) / b0``.

    Parameters
    ----------
    mass : float
        Nominal mass (kg), > 0.
    force_constant : float
        Nominal ``k_A`` (N/A), > 0.
    period : float
        Control period ``T`` (s), > 0.
    omega_o : float
        Observer bandwidth parameter (rad/s), > 0.

    References
    ----------
    .. [1] Z. Gao, "Scaling and bandwidth-parameterization based controller tuning",
       Proc. American Control Conference, 4989-4996, 2003.
    .. [2] R. Miklosovic, A. Radke, Z. Gao, "Discrete implementation and generalization
       of the extended state observer", Proc. American Control Conference, 2006 (the
       current discrete form).
    """

    code: ClassVar[int] = _kernels.ESO
    kind: ClassVar[str] = "eso"

    omega_o: float

    def __post_init__(self) -> None:
        super().__post_init__()
        set_ = object.__setattr__
        set_(self, "omega_o", check.positive("omega_o", self.omega_o, "rad/s"))

    @classmethod
    def _design(cls, stage: Stage, parameter: float) -> ExtendedStateObserver:
        """The ESO with ``omega_o = parameter`` (rad/s) on ``stage``."""
        return cls(stage.mass, stage.force_constant, stage.control_period, parameter)

    @classmethod
    def _guess(cls, bandwidth: float) -> tuple[float, float]:
        """``omega_o = 2 pi bandwidth`` and a factor 20 either side."""
        return 2 * math.pi * bandwidth, 20.0

    def model(self) -> tuple[np.ndarray, np.ndarray]:
        """ZOH ``Phi`` (3x3) and ``Gamma`` (3,) of ``[x, v, f]`` with input ``i``.

        Returns
        -------
        tuple of numpy.ndarray
            ``Phi = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]]``,
            ``Gamma = b0 [T^2/2, T, 0]``.
        """
        T = self.period
        b0 = self.force_constant / self.mass
        phi = np.array([[1.0, T, T * T / 2], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
        return phi, b0 * np.array([T * T / 2, T, 0.0])

    @property
    def design_pole(self) -> float:
        """``beta = exp(-omega_o T)``, the triple eigenvalue of the error dynamics."""
        return math.exp(-self.omega_o * self.period)

    def gain(self) -> np.ndarray:
        """``L`` with the eigenvalues of ``(I - L H) Phi`` at :attr:`design_pole`.

        Returns
        -------
        numpy.ndarray
            ``L`` (3,), SI.
        """
        phi, _ = self.model()
        h = np.array([1.0, 0.0, 0.0])
        return acker_observer(phi, h @ phi, np.full(3, self.design_pole))

    def observer_matrices(self) -> tuple[np.ndarray, ...]:
        """``(A, b_u, b_y, c)`` with ``A = (I - L H) Phi`` (see :mod:`.bandwidth`).

        Returns
        -------
        tuple of numpy.ndarray
            The observer, ``c = [0, 0, -m]``.
        """
        phi, gamma = self.model()
        L = self.gain()
        IKH = np.eye(3) - np.outer(L, [1.0, 0.0, 0.0])
        return IKH @ phi, IKH @ gamma, L, np.array([0.0, 0.0, -self.mass])

    def prediction(self) -> tuple[np.ndarray, float]:
        """The one-step prediction of the sample, ``H Phi`` and ``H Gamma``.

        Returns
        -------
        tuple
            ``(Phi[0], Gamma[0])``.
        """
        phi, gamma = self.model()
        return phi[0], float(gamma[0])
