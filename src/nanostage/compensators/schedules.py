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


@dataclass(frozen=True)
class ReferenceScaledR(VelocityScaledR):
    """``R`` scaled up with the reference speed: the law of :class:`VelocityScaledR` on
    ``|v_ref,k|``, the commanded speed, instead of the estimate.

    ``R_k = R min(1 + (|v_ref,k| / reference_velocity)**exponent, max_factor)``. The
    schedule is fixed by the trajectory (deterministic, as trajectory-driven machines
    schedule their gains): noise on the velocity estimate cannot feed back into the
    gain.

    Parameters
    ----------
    reference_velocity : float
        Reference speed (m/s) at which ``R`` has doubled, > 0.
    exponent : float
        Growth exponent, in (0, 8].
    max_factor : float
        Upper limit of the scaling, >= 1.

    Examples
    --------
    >>> from nanostage.compensators import ReferenceScaledR
    >>> ReferenceScaledR.paper().reference_velocity
    2e-05
    """

    @classmethod
    def paper(cls) -> ReferenceScaledR:
        """The defaults of :meth:`VelocityScaledR.paper` on the reference speed.

        Returns
        -------
        ReferenceScaledR
            ``reference_velocity = 2e-5 m/s``, ``exponent = 2``, ``max_factor = 1e4``.
        """
        return cls(reference_velocity=2e-5, exponent=2.0, max_factor=1e4)


@dataclass(frozen=True)
class CovarianceMatchingR(RSchedule):
    """Innovation-based adaptive ``R`` by covariance matching over a sliding window.

    With the innovations ``nu_j`` and their predicted variances ``H P-_j H'`` of the last
    ``window`` steps (the current one included),
    ``R_k = clip(mean_j(nu_j^2 - H P-_j H'), floor_factor R, max_factor R)``, the sample
    form of ``E[nu nu'] = H P- H' + R`` (Mehra 1972, section IV; Myers and Tapley 1976).
    The prior ``R`` is used until the window is full. The ceiling is what keeps the law
    usable in the loop: friction the model does not describe also shows up in the
    innovations, the law reads it as sensor noise, the larger R lowers the gain, which
    lets the innovations grow further; without a ceiling the filter decouples from the
    measurement (see docs/compensators.md).

    Parameters
    ----------
    window : int
        Innovations averaged, 10 to 1e6.
    floor_factor : float
        Lower limit of ``R_k`` as a fraction of the prior ``R``, in (0, 1].
    max_factor : float
        Upper limit of ``R_k`` as a multiple of the prior ``R``, in [1, 1e30].

    References
    ----------
    .. [1] R. K. Mehra, "Approaches to adaptive filtering", IEEE Trans. Autom. Control
       17(5), 693-698, 1972.
    .. [2] K. A. Myers, B. D. Tapley, "Adaptive sequential estimation with unknown noise
       statistics", IEEE Trans. Autom. Control 21(4), 520-523, 1976.
    """

    window: int = 2000
    floor_factor: float = 1e-6
    max_factor: float = 100.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "window", check.integer("window", self.window, 10, 10**6))
        object.__setattr__(
            self,
            "floor_factor",
            check.in_range("floor_factor", self.floor_factor, 0.0, 1.0, low_open=True),
        )
        object.__setattr__(
            self, "max_factor", check.in_range("max_factor", self.max_factor, 1.0, 1e30)
        )

    def initial_state(self) -> np.ndarray:
        """Estimate, count, ring head, window sum and the window, all zero.

        Returns
        -------
        numpy.ndarray
            ``4 + window`` zeros.
        """
        return np.zeros(_kernels.RS_BUF + self.window)


@dataclass(frozen=True)
class SageHusaR(RSchedule):
    """Sage-Husa adaptive ``R`` with a forgetting factor ``b``.

    ``R_k = clip((1 - d_k) R_{k-1} + d_k (nu_k^2 - H P-_k H'), floor_factor R,
    max_factor R)`` with ``d_k = (1 - b) / (1 - b**(k+1))`` and ``R_0 = R`` (Sage and
    Husa 1969, with the fading weights of the forgetting factor). The memory is about
    ``1 / (1 - b)`` steps; the ceiling as for :class:`CovarianceMatchingR`.

    Parameters
    ----------
    forgetting : float
        ``b``, in (0, 1).
    floor_factor : float
        Lower limit of ``R_k`` as a fraction of the prior ``R``, in (0, 1].
    max_factor : float
        Upper limit of ``R_k`` as a multiple of the prior ``R``, in [1, 1e30].

    References
    ----------
    .. [1] A. P. Sage, G. W. Husa, "Adaptive filtering with unknown prior statistics",
       Joint Automatic Control Conference, 760-769, 1969.
    """

    forgetting: float = 0.9995
    floor_factor: float = 1e-6
    max_factor: float = 100.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self,
            "forgetting",
            check.in_range("forgetting", self.forgetting, 0.0, 1.0, low_open=True, high_open=True),
        )
        object.__setattr__(
            self,
            "floor_factor",
            check.in_range("floor_factor", self.floor_factor, 0.0, 1.0, low_open=True),
        )
        object.__setattr__(
            self, "max_factor", check.in_range("max_factor", self.max_factor, 1.0, 1e30)
        )

    def initial_state(self) -> np.ndarray:
        """Estimate and step count, zero.

        Returns
        -------
        numpy.ndarray
            ``[R, k] = [0, 0]`` (the prior ``R`` is used at the first step).
        """
        return np.zeros(_kernels.RS_COUNT + 1)


#: every R law the Kalman observer accepts
SCHEDULES = (ConstantR, VelocityScaledR, ReferenceScaledR, CovarianceMatchingR, SageHusaR)


def pack_schedule(schedule: RSchedule, R: float) -> np.ndarray:
    """Pack ``schedule`` with base variance ``R`` into the kernel's layout.

    Parameters
    ----------
    schedule : RSchedule
        One of :data:`SCHEDULES`.
    R : float
        Base measurement variance, in the units the kernel works in.

    Returns
    -------
    numpy.ndarray
        ``[kind, R, v_ref, exponent, max_factor, window, forgetting, floor]``.
    """
    row = np.array([_kernels.CONSTANT, R, 1.0, 1.0, 1.0, 1.0, 0.5, 0.0])
    if isinstance(schedule, VelocityScaledR):
        kind = (
            _kernels.REFERENCE_SCALED
            if isinstance(schedule, ReferenceScaledR)
            else _kernels.VELOCITY_SCALED
        )
        row[[0, 2, 3, 4]] = (
            kind,
            schedule.reference_velocity,
            schedule.exponent,
            schedule.max_factor,
        )
    elif isinstance(schedule, CovarianceMatchingR):
        row[0] = _kernels.COVARIANCE_MATCHING
        row[4] = schedule.max_factor
        row[5] = schedule.window
        row[7] = schedule.floor_factor * R
    elif isinstance(schedule, SageHusaR):
        row[0] = _kernels.SAGE_HUSA
        row[4] = schedule.max_factor
        row[6] = schedule.forgetting
        row[7] = schedule.floor_factor * R
    return row
