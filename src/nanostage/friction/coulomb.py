"""Coulomb plus viscous friction with Karnopp's stick band (the Stribeck kernel, Fs = Fc)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import _validate as check
from . import _kernels
from ._base import FrictionModel
from .stribeck import DEFAULT_STICK_VELOCITY


@dataclass(frozen=True)
class Coulomb(FrictionModel):
    """Coulomb plus viscous friction, with Karnopp's stick band.

    ``F = Fc sgn(v) + sigma2 v`` in sliding; at rest the slider sticks while the
    applied force stays within ``+-Fc`` (see :class:`Stribeck` for the stick logic; this
    model is the Stribeck model with ``Fs = Fc``).

    Parameters
    ----------
    coulomb_force : float
        ``Fc``, Coulomb force (N), > 0.
    viscous_coefficient : float
        ``sigma2``, viscous friction coefficient (N s/m), >= 0.
    stick_velocity : float
        Karnopp's stick band half-width (m/s), >= 0.

    References
    ----------
    .. [1] H. Olsson, K. J. Astrom, C. Canudas de Wit, M. Gafvert, P. Lischinsky,
       "Friction models and friction compensation", Eur. J. Control 4, 176-195, 1998.

    Examples
    --------
    >>> from nanostage.friction import Coulomb
    >>> Coulomb(coulomb_force=2.0, viscous_coefficient=10.0).steady_state([-0.1, 0.1])
    array([-3.,  3.])
    """

    coulomb_force: float
    viscous_coefficient: float = 0.0
    stick_velocity: float = DEFAULT_STICK_VELOCITY

    code: ClassVar[int] = _kernels.STATIC

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "coulomb_force", check.positive("coulomb_force", self.coulomb_force, "N")
        )
        object.__setattr__(
            self,
            "viscous_coefficient",
            check.nonnegative("viscous_coefficient", self.viscous_coefficient, "N s/m"),
        )
        object.__setattr__(
            self, "stick_velocity", check.nonnegative("stick_velocity", self.stick_velocity, "m/s")
        )

    @property
    def n_states(self) -> int:
        """Static model: no internal state."""
        return 0

    def pack(self) -> np.ndarray:
        """The :class:`Stribeck` layout with ``Fs = Fc``."""
        fc = self.coulomb_force
        return np.array([fc, fc, 1.0, 1.0, self.viscous_coefficient, self.stick_velocity])

    def steady_state(self, velocity: np.ndarray | float) -> np.ndarray:
        """Steady-state friction ``Fc sgn(v) + sigma2 v``.

        Parameters
        ----------
        velocity : array_like
            Constant sliding velocity (m/s).

        Returns
        -------
        numpy.ndarray
            Friction force (N), same shape as ``velocity``.
        """
        v = np.asarray(velocity, dtype=np.float64)
        return self.coulomb_force * np.sign(v) + self.viscous_coefficient * v
