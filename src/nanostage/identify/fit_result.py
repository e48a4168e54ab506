"""An identified friction model with its parameters, uncertainty and fit quality.

:class:`FitResult` is what every fit returns (and ``identification.json`` lists);
:func:`from_idim` makes the Coulomb-viscous one from an IDIM-LS result. :data:`MODELS`
names the models in the order they are identified.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..friction import Coulomb, FrictionModel

if TYPE_CHECKING:  # pragma: no cover
    from .idim import IDIMResult

MODELS = ("coulomb-viscous", "stribeck", "lugre", "gms")


@dataclass(frozen=True, eq=False)
class FitResult:
    """One identified friction model with its parameters, uncertainty and fit quality.

    Parameters
    ----------
    name : str
        ``coulomb-viscous``, ``stribeck``, ``lugre`` or ``gms``.
    friction : FrictionModel
        The identified model (without the offset).
    offset : float
        Force offset identified with it (N): the data are ``friction + offset``.
    values : dict of str to float
        Parameters in SI with their unit in the name.
    std_errors : dict of str to float
        Their standard errors.
    rms_residual : float
        RMS of data minus model over the fitted samples (N).
    n_samples : int
        Samples in the fit.
    method : str
        How it was fitted.
    at_bound : tuple of str
        Parameters that ended on a bound of the search.
    success : bool
        The optimiser's convergence flag.
    velocity, data, model : numpy.ndarray
        The fitted samples: velocity (m/s), data (N) and model (N), for plots.
    time : numpy.ndarray, optional
        Their times (s), for the dynamic fits.
    """

    name: str
    friction: FrictionModel
    offset: float
    values: dict[str, float]
    std_errors: dict[str, float]
    rms_residual: float
    n_samples: int
    method: str
    at_bound: tuple[str, ...] = ()
    success: bool = True
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    data: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    model: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    time: np.ndarray | None = field(default=None, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """Parameters with standard errors and fit quality as plain values.

        Returns
        -------
        dict
            For ``identification.json``.
        """
        return {
            "method": self.method,
            "parameters": {
                k: {"value": v, "std_error": _finite_or_none(self.std_errors.get(k))}
                for k, v in self.values.items()
            },
            "unidentified": [k for k, e in self.std_errors.items() if not math.isfinite(e)],
            "rms_residual_n": self.rms_residual,
            "n_samples": self.n_samples,
            "at_bound": list(self.at_bound),
            "converged": self.success,
        }


def _finite_or_none(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else x


def from_idim(idim: IDIMResult) -> FitResult:
    """The Coulomb-viscous model of an IDIM-LS result.

    Parameters
    ----------
    idim : IDIMResult
        The least-squares identification.

    Returns
    -------
    FitResult
        ``coulomb-viscous`` with mass, Fv, Fc and offset and their standard errors.
    """
    fc = idim.values["coulomb_force_n"]
    fv = idim.values["viscous_n_s_per_m"]
    if fc <= 0 or fv < 0:
        raise ValueError(
            "IDIM-LS found no dissipative friction (coulomb_force_n = "
            f"{fc:.4g}, viscous_n_s_per_m = {fv:.4g}); the log may not excite the friction"
        )
    u = idim.used
    return FitResult(
        name="coulomb-viscous",
        friction=Coulomb(coulomb_force=fc, viscous_coefficient=fv),
        offset=idim.values["offset_n"],
        values=dict(idim.values),
        std_errors=dict(idim.std_errors),
        rms_residual=idim.rms_residual,
        n_samples=idim.n_used,
        method="IDIM-LS on the filtered position (linear least squares)",
        velocity=idim.velocity[u],
        data=(idim.force - idim.values["mass_kg"] * idim.acceleration)[u],
        model=(idim.predicted - idim.values["mass_kg"] * idim.acceleration)[u],
    )
