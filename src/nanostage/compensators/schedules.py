"""Schedules of the measurement variance ``R`` of the friction observer."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _validate as check
from ._kernels import kalman as _kernels


class RSchedule:
    """Base of the R laws: a law keeps its own state array in the compiled filter."""

    def initial_state(self) -> np.ndarray:
        """The law's state at the start of a run (empty: the laws here keep none).

        Returns
        -------
        numpy.ndarray
            Float64 state in the kernel's layout.
        """
        return np.zeros(0)


@dataclass(frozen=True)
class ConstantR(RSchedule):
    """``R_k = R`` at every step (the paper's first variant)."""


@dataclass(frozen=True)
class VelocityScaledR(RSchedule):
    """``R`` scaled up with the estimated speed (the paper's adaptive variant).

    ``R_k = R min(1 + (|v_pred| / reference_velocity)**exponent, max_factor)``

    with ``v_pred`` the observer's predicted velocity at step ``k``. At rest and at slow
    speed the observer keeps its full bandwidth (pre-sliding, reversals); at high speed
    the larger ``R`` lowers the gain, so measurement noise and stick-slip no longer drive
    the friction estimate into oscillation. The founding paper states only that R is
    raised with the velocity; this law and its defaults are nanostage's reconstruction.

    Parameters
    ----------
    reference_velocity : float
        Speed (m/s) at which ``R`` has doubled, > 0.
    exponent : float
        Growth exponent, in (0, 8].
    max_factor : float
        Upper limit of the scaling, >= 1.

    Examples
    --------
    >>> from nanostage.compensators import VelocityScaledR
    >>> VelocityScaledR(reference_velocity=1e-5).factor(1e-5)
    2.0
    """

    reference_velocity: float
    exponent: float = 2.0
    max_factor: float = 1e4

    def __post_init__(self) -> None:
        # store the validated floats (a string or numpy scalar must not reach the kernel)
        set_ = object.__setattr__
        set_(
            self,
            "reference_velocity",
            check.positive("reference_velocity", self.reference_velocity, "m/s"),
        )
        set_(self, "exponent", check.in_range("exponent", self.exponent, 0.0, 8.0, low_open=True))
        set_(self, "max_factor", check.in_range("max_factor", self.max_factor, 1.0, 1e12))

    @classmethod
    def paper(cls) -> VelocityScaledR:
        """Defaults for the paper's linear move (0.4 mm/s): ``R`` x 2 at 20 µm/s.

        Returns
        -------
        VelocityScaledR
            ``reference_velocity = 2e-5 m/s``, ``exponent = 2``, ``max_factor = 1e4``.
        """
        return cls(reference_velocity=2e-5, exponent=2.0, max_factor=1e4)

    def factor(self, velocity: np.ndarray | float) -> np.ndarray | float:
        """The scaling ``R_k / R`` at ``velocity`` (m/s), vectorised.

        Parameters
        ----------
        velocity : array_like
            Estimated velocity (m/s).

        Returns
        -------
        float or numpy.ndarray
            ``min(1 + (|v| / v_ref)**exponent, max_factor)``.
        """
        f = np.minimum(
            1.0 + (np.abs(velocity) / self.reference_velocity) ** self.exponent, self.max_factor
        )
        return float(f) if np.ndim(f) == 0 else f


def pack_schedule(schedule: ConstantR | VelocityScaledR, R: float) -> np.ndarray:
    """Pack ``schedule`` with base variance ``R`` into the kernel's layout.

    Parameters
    ----------
    schedule : ConstantR or VelocityScaledR
        The schedule.
    R : float
        Base measurement variance, in the units the kernel works in.

    Returns
    -------
    numpy.ndarray
        ``[kind, R, v_ref, exponent, max_factor]``.
    """
    if isinstance(schedule, VelocityScaledR):
        return np.array(
            [
                _kernels.VELOCITY_SCALED,
                R,
                schedule.reference_velocity,
                schedule.exponent,
                schedule.max_factor,
            ]
        )
    return np.array([_kernels.CONSTANT, R, 1.0, 1.0, 1.0])
