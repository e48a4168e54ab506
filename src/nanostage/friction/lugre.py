"""The LuGre dynamic friction model."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import _validate as check
from . import _kernels
from ._base import FrictionModel
from ._curve import StribeckSliding, check_stribeck


@dataclass(frozen=True)
class LuGre(StribeckSliding, FrictionModel):
    """LuGre friction: elastic bristles whose deflection ``z`` follows the motion.

    ``dz/dt = v - sigma0 |v| z / g(v)``,
    ``F = sigma0 z + sigma1 dz/dt + sigma2 v``,
    ``g(v) = Fc + (Fs - Fc) exp(-|v/vs|**delta)``
    (Canudas de Wit et al. 1995, eqs. 2-4). In steady sliding ``z = sgn(v) g(v)/sigma0``
    and ``F = sgn(v) g(v) + sigma2 v``. The kernel integrates ``z`` exactly with the
    velocity held over each step, so it is stable for any step and stiffness.

    Parameters
    ----------
    bristle_stiffness : float
        ``sigma0`` (N/m), > 0.
    bristle_damping : float
        ``sigma1`` (N s/m), >= 0.
    viscous_coefficient : float
        ``sigma2`` (N s/m), >= 0.
    coulomb_force : float
        ``Fc`` (N), > 0.
    static_force : float
        ``Fs`` (N), >= ``coulomb_force``.
    stribeck_velocity : float
        ``vs`` (m/s), > 0.
    stribeck_exponent : float
        ``delta``, in (0, 10]; 2 in the original paper.

    References
    ----------
    .. [1] C. Canudas de Wit, H. Olsson, K. J. Astrom, P. Lischinsky, "A new model for
       control of systems with friction", IEEE Trans. Autom. Control 40(3), 419-425,
       1995.

    Examples
    --------
    Table I of [1]:

    >>> import math
    >>> from nanostage.friction import LuGre
    >>> model = LuGre(1e5, math.sqrt(1e5), 0.4, 1.0, 1.5, 1e-3)
    >>> round(float(model.steady_state(1e-3)), 4)
    1.1843
    """

    bristle_stiffness: float
    bristle_damping: float
    viscous_coefficient: float
    coulomb_force: float
    static_force: float
    stribeck_velocity: float
    stribeck_exponent: float = 2.0

    code: ClassVar[int] = _kernels.LUGRE

    def __post_init__(self) -> None:
        object.__setattr__(
            self,
            "bristle_stiffness",
            check.positive("bristle_stiffness", self.bristle_stiffness, "N/m"),
        )
        object.__setattr__(
            self,
            "bristle_damping",
            check.nonnegative("bristle_damping", self.bristle_damping, "N s/m"),
        )
        object.__setattr__(
            self,
            "viscous_coefficient",
            check.nonnegative("viscous_coefficient", self.viscous_coefficient, "N s/m"),
        )
        check_stribeck(self)

    @property
    def n_states(self) -> int:
        """One state: the mean bristle deflection ``z`` (m)."""
        return 1

    def pack(self) -> np.ndarray:
        """``[sigma0, sigma1, sigma2, Fc, Fs, vs, delta]`` as float64."""
        return np.array(
            [
                self.bristle_stiffness,
                self.bristle_damping,
                self.viscous_coefficient,
                self.coulomb_force,
                self.static_force,
                self.stribeck_velocity,
                self.stribeck_exponent,
            ]
        )
