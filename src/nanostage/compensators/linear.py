"""The common base of the linear compensators in one state-space form (the disturbance
observer and the extended-state observer): validation of the nominal plant, the design
matched to a bandwidth, the bandwidth itself and the kernel's packing."""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import _validate as check
from ._base import Compensator
from ._kernels import linear as _lin
from .bandwidth import bandwidth_hz, match_bandwidth

if TYPE_CHECKING:  # pragma: no cover
    from ..stage import Stage


def pack_linear(
    code: int,
    force_constant: float,
    A: np.ndarray,
    b_u: np.ndarray,
    b_y: np.ndarray,
    c: np.ndarray,
    h: np.ndarray,
    h_u: float,
    initial_position: float,
    predicts: bool,
) -> tuple[int, np.ndarray, np.ndarray]:
    """Flat parameters and state of :func:`~nanostage.compensators._kernels.linear.linear_step`.

    Parameters
    ----------
    code : int
        The kernel code.
    force_constant : float
        Nominal ``k_A`` (N/A).
    A, b_u, b_y, c : numpy.ndarray
        ``o_k = A o_{k-1} + b_u u_{k-1} + b_y y_k``, ``F_hat_k = c o_k``.
    h, h_u : numpy.ndarray, float
        One-step prediction of the sample ``h o_{k-1} + h_u u_{k-1}``.
    initial_position : float
        Position (m) at the start of the run.
    predicts : bool
        Whether ``h, h_u`` are a prediction (the innovation column is 0 otherwise).

    Returns
    -------
    tuple
        ``(code, params, state)``.
    """
    n = A.shape[0]
    params = np.concatenate(([n, force_constant, h_u, float(predicts)], A.ravel(), b_u, b_y, c, h))
    state = np.zeros(1 + 2 * n)
    state[_lin.S_Y0] = check.finite("initial_position", initial_position, "m")
    return code, np.ascontiguousarray(params, dtype=np.float64), state


@dataclass(frozen=True, eq=False)
class LinearObserver(Compensator):
    """Base of a linear observer ``o_k = A o_{k-1} + b_u u_{k-1} + b_y y_k``,
    ``F_hat_k = c o_k`` on the nominal double integrator (not registered itself).

    A subclass gives :meth:`observer_matrices`, optionally :meth:`prediction`, and its
    design from one parameter that sets the bandwidth (:meth:`_design`, with the start
    of the bracket :meth:`_guess`); :meth:`matched`, :meth:`for_stage`,
    :meth:`disturbance_bandwidth_hz` and :meth:`pack` follow.

    Parameters
    ----------
    mass : float
        Nominal mass (kg), > 0.
    force_constant : float
        Nominal ``k_A`` (N/A), > 0.
    period : float
        Control period ``T`` (s), > 0.
    """

    mass: float
    force_constant: float
    period: float

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "mass", check.positive("mass", self.mass, "kg"))
        set_(self, "force_constant", check.positive("force_constant", self.force_constant, "N/A"))
        set_(self, "period", check.positive("period", self.period, "s"))

    @classmethod
    @abstractmethod
    def _design(cls, stage: Stage, parameter: float, **fixed: Any) -> LinearObserver:
        """The observer on ``stage`` with the bandwidth-setting ``parameter``."""

    @classmethod
    @abstractmethod
    def _guess(cls, bandwidth: float, **fixed: Any) -> tuple[float, float]:
        """A parameter near ``bandwidth`` (Hz) and the factor of the bracket around it."""

    @abstractmethod
    def observer_matrices(self) -> tuple[np.ndarray, ...]:
        """``(A, b_u, b_y, c)`` of the discrete observer (see :mod:`.bandwidth`)."""

    def prediction(self) -> tuple[np.ndarray, float] | None:
        """``(h, h_u)`` of the one-step prediction of the sample, or None (no innovation).

        Returns
        -------
        tuple or None
            None here.
        """
        return None

    @classmethod
    def for_stage(cls, stage: Stage) -> LinearObserver:
        """The observer whose disturbance bandwidth equals the paper's Kalman observer's.

        Parameters
        ----------
        stage : Stage
            The nominal model.

        Returns
        -------
        LinearObserver
            The observer (its class's defaults for every other design parameter).
        """
        from .kalman import KalmanFrictionObserver

        target = KalmanFrictionObserver.paper(stage).disturbance_bandwidth_hz()
        return cls.matched(stage, target)

    @classmethod
    def matched(cls, stage: Stage, bandwidth: float, **fixed: Any) -> LinearObserver:
        """The observer whose disturbance bandwidth is ``bandwidth`` (Hz).

        Parameters
        ----------
        stage : Stage
            The nominal model.
        bandwidth : float
            Target -3 dB frequency (Hz), below the Nyquist rate.
        **fixed
            The subclass's other design parameters (the DOB's ``order``).

        Returns
        -------
        LinearObserver
            The observer.
        """
        T = stage.control_period
        bw = check.in_range("bandwidth", bandwidth, 0.0, 0.5 / T, "Hz", low_open=True)
        guess, span = cls._guess(bw, **fixed)
        p = match_bandwidth(
            lambda x: cls._design(stage, x, **fixed).observer_matrices(),
            stage.mass,
            T,
            bw,
            guess / span,
            guess * span,
        )
        return cls._design(stage, p, **fixed)

    def disturbance_bandwidth_hz(self) -> float:
        """-3 dB frequency of ``F -> F_hat`` (:func:`.bandwidth.bandwidth_hz`), Hz.

        Returns
        -------
        float
            Bandwidth (Hz).
        """
        return bandwidth_hz(self.observer_matrices(), self.mass, self.period)

    def pack(self, initial_position: float = 0.0) -> tuple[int, np.ndarray, np.ndarray]:
        """Kernel code, flat parameters and state (positions relative to the first).

        Parameters
        ----------
        initial_position : float
            Position (m) at the start of the run.

        Returns
        -------
        code : int
            The class's kernel code.
        params, state : numpy.ndarray
            The layout of :mod:`nanostage.compensators._kernels.linear` (with
            :meth:`prediction` as the innovation's prediction row, zeros without one).
        """
        A, b_u, b_y, c = self.observer_matrices()
        pred = self.prediction()
        h, h_u = (np.zeros(A.shape[0]), 0.0) if pred is None else pred
        return pack_linear(
            self.code,
            self.force_constant,
            A,
            b_u,
            b_y,
            c,
            h,
            h_u,
            initial_position,
            pred is not None,
        )
