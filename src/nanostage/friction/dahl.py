"""The Dahl friction model."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import _validate as check
from . import _kernels
from ._base import FrictionModel

MAX_EXPONENT = 10.0


@dataclass(frozen=True)
class Dahl(FrictionModel):
    """Dahl friction: a rate-independent spring in pre-sliding that saturates at ``Fc``.

    ``dF/dx = sigma0 |1 - (F/Fc) sgn(v)|**alpha sgn(1 - (F/Fc) sgn(v))``

    ([1]_, [2]_). The force depends on the path ``x`` only, not on the rate: at
    ``F = 0`` the slope is ``sigma0``; after a reversal from steady sliding
    (``F = -Fc``) it is ``sigma0 2**alpha``; in steady sliding ``F = Fc sgn(v)``. There
    is no Stribeck effect and no stiction. With the velocity held over a step the
    equation has a closed form in the distance ``|v| dt`` (exponential for
    ``alpha = 1``, a power law otherwise, reaching ``Fc`` in a finite distance when
    ``alpha < 1``), which the kernel applies exactly, so any step and stiffness is stable.

    Symbols: ``sigma0`` = ``stiffness``, ``Fc`` = ``coulomb_force``, ``alpha`` =
    ``exponent``. State: ``[F]`` (N).

    Parameters
    ----------
    stiffness : float
        ``sigma0``, rest stiffness (N/m), > 0: slope of ``F(x)`` where ``F = 0``.
    coulomb_force : float
        ``Fc``, Coulomb force (N), > 0.
    exponent : float
        ``alpha``, shape of the force-displacement curve, in (0, 10]; 1 is the usual
        choice ([2]_). The upper bound keeps ``|y|**alpha`` clear of overflow.

    References
    ----------
    .. [1] P. R. Dahl, "A solid friction model", Technical Report TOR-0158(3107-18)-1,
       The Aerospace Corporation, El Segundo, CA, 1968.
    .. [2] H. Olsson, K. J. Astrom, C. Canudas de Wit, M. Gafvert, P. Lischinsky,
       "Friction models and friction compensation", European Journal of Control 4(3),
       176-195, 1998.

    Examples
    --------
    The force approaches ``Fc`` over a few ``Fc / sigma0`` of travel:

    >>> import numpy as np
    >>> from nanostage.friction import Dahl, response
    >>> model = Dahl(stiffness=1e5, coulomb_force=1.0)
    >>> f = response(model, np.full(100, 1e-3), 1e-4)  # 10 um at 1 mm/s
    >>> round(float(f[-1]), 6)  # 1 - exp(-sigma0 x / Fc), x = 10 um
    0.632121
    """

    stiffness: float
    coulomb_force: float
    exponent: float = 1.0

    code: ClassVar[int] = _kernels.DAHL

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness", check.positive("stiffness", self.stiffness, "N/m"))
        object.__setattr__(
            self, "coulomb_force", check.positive("coulomb_force", self.coulomb_force, "N")
        )
        object.__setattr__(
            self,
            "exponent",
            check.in_range("exponent", self.exponent, 0.0, MAX_EXPONENT, low_open=True),
        )

    @property
    def n_states(self) -> int:
        """One state: the friction force ``F`` (N)."""
        return 1

    def pack(self) -> np.ndarray:
        """``[sigma0, Fc, alpha]`` as float64."""
        return np.array([self.stiffness, self.coulomb_force, self.exponent], dtype=np.float64)

    def steady_state(self, velocity: np.ndarray | float) -> np.ndarray:
        """Friction in steady sliding, ``Fc sgn(v)``.

        Parameters
        ----------
        velocity : array_like
            Sliding velocity (m/s).

        Returns
        -------
        numpy.ndarray
            Friction force (N), 0 where ``v = 0``, same shape as ``velocity``.
        """
        v = np.asarray(velocity, dtype=np.float64)
        return self.coulomb_force * np.sign(v)
