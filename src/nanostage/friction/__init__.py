"""Friction models of the literature, each a frozen dataclass with a compiled step.

Sign convention: ``F`` is the friction force on the slider, opposing motion; the plant
is ``m dv/dt = k_A i - F`` and in steady sliding ``F`` has the sign of ``v``.

=================  ======================================  ===========================
model              regime                                  source
=================  ======================================  ===========================
``Coulomb``        sliding, Coulomb + viscous, stick band   Olsson et al. 1998
``Stribeck``       sliding with Stribeck effect            Armstrong-Helouvry 1994
``Dahl``           pre-sliding spring, rate independent    Dahl 1968
``LuGre``          bristles: pre-sliding + Stribeck        Canudas de Wit et al. 1995
``ElastoPlastic``  LuGre without drift below break-away    Dupont et al. 2002
``GMS``            Maxwell-slip hysteresis, memory         Al-Bender et al. 2005
=================  ======================================  ===========================
"""

from ._base import FrictionModel
from ._curve import stribeck_curve
from .coulomb import Coulomb
from .dahl import Dahl
from .elastoplastic import ElastoPlastic
from .gms import GMS
from .lugre import LuGre
from .response import MassResponse, mass_response, response
from .stribeck import Stribeck

__all__ = [
    "GMS",
    "Coulomb",
    "Dahl",
    "ElastoPlastic",
    "FrictionModel",
    "LuGre",
    "MassResponse",
    "Stribeck",
    "mass_response",
    "response",
    "stribeck_curve",
]
