"""The single-state elasto-plastic friction model."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .. import _validate as check
from . import _kernels
from ._base import FrictionModel
from ._curve import StribeckSliding, check_stribeck


@dataclass(frozen=True)
class ElastoPlastic(StribeckSliding, FrictionModel):
    """Elasto-plastic friction: LuGre bristles that are purely elastic below break-away.

    ``dz/dt = v (1 - alpha(z, v) z / z_ss(v))``, ``z_ss(v) = sgn(v) g(v) / sigma0``,

    ``F = sigma0 z + sigma1 dz/dt + sigma2 v``, ``g(v) = Fc + (Fs - Fc) exp(-|v/vs|**delta)``,

    ``alpha(z, v)`` = 0 where ``|z| <= z_ba`` or ``sgn(z) != sgn(v)``;
    ``0.5 sin(pi (|z| - (z_max + z_ba)/2) / (z_max - z_ba)) + 0.5`` where
    ``z_ba < |z| < z_max``; 1 where ``|z| >= z_max``, with ``z_max = |z_ss(v)|``
    ([1]_). Below the break-away deflection ``z_ba`` the bristle is a spring
    (``dz/dt = v``), so a force that keeps ``|z| <= z_ba`` produces no plastic
    displacement: unlike LuGre, the model does not drift under a small oscillating
    force. In steady sliding ``z = z_ss`` and ``F = sgn(v) g(v) + sigma2 v``, the LuGre
    curve. ``alpha`` is ``C^1`` in ``z``.

    The kernel integrates ``z`` with the velocity held over each step, region by region
    in the distance ``|v| dt``: exactly in the elastic and plastic regions, and in the
    transition by inverting the flow's quadrature (Newton iteration with Gauss-Legendre
    quadrature), exact to rounding for any step; ``|z|`` never overshoots ``z_max``.

    Symbols: ``sigma0`` = ``bristle_stiffness``, ``sigma1`` = ``bristle_damping``,
    ``sigma2`` = ``viscous_coefficient``, ``Fc`` = ``coulomb_force``, ``Fs`` =
    ``static_force``, ``vs`` = ``stribeck_velocity``, ``delta`` = ``stribeck_exponent``,
    ``z_ba`` = ``breakaway_displacement``. State: ``[z]`` (m).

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
        ``delta``, in (0, 10]; 2 in [2]_.
    breakaway_displacement : float
        ``z_ba`` (m), keyword only, in ``[0, Fc / sigma0)`` so that ``z_ba < z_max``
        at every velocity. The bristle is purely elastic while ``|z| <= z_ba``.

    References
    ----------
    .. [1] P. Dupont, V. Hayward, B. Armstrong, F. Altpeter, "Single state elastoplastic
       friction models", IEEE Trans. Autom. Control 47(5), 787-792, 2002.
    .. [2] C. Canudas de Wit, H. Olsson, K. J. Astrom, P. Lischinsky, "A new model for
       control of systems with friction", IEEE Trans. Autom. Control 40(3), 419-425,
       1995.

    Examples
    --------
    The LuGre parameters of [2]_ with a break-away deflection of half ``Fc / sigma0``:

    >>> import math
    >>> from nanostage.friction import ElastoPlastic
    >>> model = ElastoPlastic(
    ...     1e5, math.sqrt(1e5), 0.4, 1.0, 1.5, 1e-3, breakaway_displacement=5e-6
    ... )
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
    breakaway_displacement: float = field(kw_only=True)

    code: ClassVar[int] = _kernels.ELASTOPLASTIC

    def __post_init__(self) -> None:
        sigma0 = check.positive("bristle_stiffness", self.bristle_stiffness, "N/m")
        object.__setattr__(self, "bristle_stiffness", sigma0)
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
        # z_ba < Fc/sigma0 <= g(v)/sigma0 = z_max for every v
        z_ba = check.in_range(
            "breakaway_displacement",
            self.breakaway_displacement,
            0.0,
            self.coulomb_force / sigma0,
            "m",
            high_open=True,
        )
        object.__setattr__(self, "breakaway_displacement", z_ba)

    @property
    def n_states(self) -> int:
        """One state: the mean bristle deflection ``z`` (m)."""
        return 1

    def pack(self) -> np.ndarray:
        """``[sigma0, sigma1, sigma2, Fc, Fs, vs, delta, z_ba]`` as float64."""
        return np.array(
            [
                self.bristle_stiffness,
                self.bristle_damping,
                self.viscous_coefficient,
                self.coulomb_force,
                self.static_force,
                self.stribeck_velocity,
                self.stribeck_exponent,
                self.breakaway_displacement,
            ],
            dtype=np.float64,
        )
