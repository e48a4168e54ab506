"""Static friction with the Stribeck curve and Karnopp's stick band."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import _validate as check
from . import _kernels
from ._base import FrictionModel
from ._curve import StribeckSliding, check_stribeck

DEFAULT_STICK_VELOCITY = 1e-9  # m/s, below the slowest motion of interest (1 nm/s)


@dataclass(frozen=True)
class Stribeck(StribeckSliding, FrictionModel):
    """Static friction with the Stribeck effect and Karnopp's stick band.

    Sliding (Armstrong-Helouvry et al. 1994; Canudas de Wit et al. 1995, eq. 4):

    ``F = sgn(v) g(v) + sigma2 v``, ``g(v) = Fc + (Fs - Fc) exp(-|v/vs|**delta)``.

    At zero velocity the force is undetermined in ``[-Fs, Fs]``. In a simulated mass,
    Karnopp's treatment (Karnopp 1985) is used: when ``|v| <= stick_velocity``, or when
    sliding friction would reverse the velocity within the integration step, the
    friction equals the force that holds the slider at rest, limited to ``+-Fs``. The
    slider therefore sticks until the applied force exceeds ``Fs``. For a prescribed
    velocity history the force is 0 inside the band.

    Parameters
    ----------
    coulomb_force : float
        ``Fc``, Coulomb force (N), > 0.
    static_force : float
        ``Fs``, static (break-away) force (N), >= ``coulomb_force``.
    stribeck_velocity : float
        ``vs``, Stribeck velocity (m/s), > 0.
    stribeck_exponent : float
        ``delta``, shape exponent of the Stribeck curve, in (0, 10]; 2 is Gaussian.
    viscous_coefficient : float
        ``sigma2``, viscous friction coefficient (N s/m), >= 0.
    stick_velocity : float
        Karnopp's stick band half-width (m/s), >= 0.

    References
    ----------
    .. [1] B. Armstrong-Helouvry, P. Dupont, C. Canudas de Wit, "A survey of models,
       analysis tools and compensation methods for the control of machines with
       friction", Automatica 30(7), 1083-1138, 1994.
    .. [2] D. Karnopp, "Computer simulation of stick-slip friction in mechanical dynamic
       systems", ASME J. Dyn. Syst. Meas. Control 107, 100-103, 1985.

    Examples
    --------
    >>> from nanostage.friction import Stribeck
    >>> model = Stribeck(coulomb_force=1.0, static_force=1.5, stribeck_velocity=1e-3)
    >>> float(model.steady_state(1.0))
    1.0
    """

    coulomb_force: float
    static_force: float
    stribeck_velocity: float
    stribeck_exponent: float = 2.0
    viscous_coefficient: float = 0.0
    stick_velocity: float = DEFAULT_STICK_VELOCITY

    code: ClassVar[int] = _kernels.STATIC

    def __post_init__(self) -> None:
        check_stribeck(self)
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
        """``[Fc, Fs, vs, delta, sigma2, v_stick]`` as float64."""
        return np.array(
            [
                self.coulomb_force,
                self.static_force,
                self.stribeck_velocity,
                self.stribeck_exponent,
                self.viscous_coefficient,
                self.stick_velocity,
            ]
        )
