"""A tour of the friction models: steady-state curves and pre-sliding hysteresis."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

from ... import _validate as check
from ..._version import __version__
from ...friction import GMS, Coulomb, Dahl, ElastoPlastic, FrictionModel, LuGre, Stribeck, response
from ...io import atomic_write_text, staged_directory
from ...report.html import Figure, Section

# Canudas de Wit et al. 1995, Table I, shared by every model of the tour
FC, FS, VS, SIGMA0, SIGMA2 = 1.0, 1.5, 1e-3, 1e5, 0.4
SIGMA1 = math.sqrt(SIGMA0)


def default_models() -> dict[str, FrictionModel]:
    """One instance of each model, on the parameters of Canudas de Wit et al. 1995.

    Returns
    -------
    dict of str to FrictionModel
        Models keyed by name. The pre-sliding models share ``Fc = 1 N``, ``Fs = 1.5 N``,
        ``vs = 1 mm/s`` and an initial stiffness of the order of ``sigma0 = 1e5 N/m``.
    """
    return {
        "Coulomb": Coulomb(coulomb_force=FC, viscous_coefficient=SIGMA2),
        "Stribeck": Stribeck(FC, FS, VS, viscous_coefficient=SIGMA2),
        "Dahl": Dahl(stiffness=SIGMA0, coulomb_force=FC),
        "LuGre": LuGre(SIGMA0, SIGMA1, SIGMA2, FC, FS, VS),
        "ElastoPlastic": ElastoPlastic(
            SIGMA0, SIGMA1, SIGMA2, FC, FS, VS, breakaway_displacement=0.5 * FC / SIGMA0
        ),
        # parabolic virgin curve with initial stiffness 2 Fs / delta = sigma0
        "GMS": GMS.from_presliding(
            coulomb_force=FC,
            static_force=FS,
            presliding_distance=2 * FS / SIGMA0,
            n_elements=10,
            stribeck_velocity=VS,
            viscous_coefficient=SIGMA2,
        ),
    }


def reversal_path(reversals: np.ndarray, speed: float, dt: float) -> np.ndarray:
    """Velocity history of a piecewise-constant-speed motion through reversal points.

    Parameters
    ----------
    reversals : array_like
        Positions (m) visited in turn, starting from 0.
    speed : float
        Constant speed (m/s) between reversal points, > 0.
    dt : float
        Step (s), > 0.

    Returns
    -------
    numpy.ndarray
        Velocity per step (m/s); its cumulative sum times ``dt`` passes the reversals.
    """
    points = np.concatenate(([0.0], check.array_1d("reversals", reversals)))
    speed = check.positive("speed", speed, "m/s")
    dt = check.positive("dt", dt, "s")
    legs = []
    for a, b in pairwise(points):
        n = max(1, round(abs(b - a) / (speed * dt)))
        legs.append(np.full(n, (b - a) / (n * dt)))
    return np.concatenate(legs)


@dataclass(frozen=True)
class FrictionTour:
    """Steady-state curves and pre-sliding hysteresis of several friction models.

    Parameters
    ----------
    velocity : numpy.ndarray
        Velocity grid of the steady-state curves (m/s).
    steady : dict of str to numpy.ndarray
        Steady-state friction (N) on ``velocity``, per model.
    displacement : numpy.ndarray
        Displacement of the slow reversal path (m).
    hysteresis : dict of str to numpy.ndarray
        Friction (N) along ``displacement``, per dynamic model.
    parameters : dict
        Each model's parameters, as given.
    """

    velocity: np.ndarray
    steady: dict[str, np.ndarray]
    displacement: np.ndarray
    hysteresis: dict[str, np.ndarray]
    parameters: dict = field(default_factory=dict)

    def plot(self):
        """Draw the tour (steady-state curves, hysteresis loops).

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        from .figures import plot_friction_tour

        return plot_friction_tour(self)

    def summary(self) -> dict[str, Any]:
        """The tour's ``summary.json``: each model, its sliding force, its pre-sliding peak.

        Returns
        -------
        dict
            JSON-ready.
        """
        return {
            "nanostage_version": __version__,
            "models": self.parameters,
            "steady_state_at_1mm_per_s_n": {
                name: float(curve[abs(self.velocity - 1e-3).argmin()])
                for name, curve in self.steady.items()
            },
            "presliding_peak_force_n": {
                name: float(abs(force).max()) for name, force in self.hysteresis.items()
            },
        }

    def save(self, out: Path) -> Section:
        """Write ``friction_models.png`` and ``summary.json`` into ``out``.

        Parameters
        ----------
        out : pathlib.Path
            Folder (created if missing).

        Returns
        -------
        Section
            The figure, as a report section.
        """
        import matplotlib.pyplot as plt

        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        fig = self.plot()
        try:
            fig.savefig(out / "friction_models.png", dpi=120)
        finally:
            plt.close(fig)
        atomic_write_text(out / "summary.json", json.dumps(self.summary(), indent=2) + "\n")
        caption = "Steady-state friction curves and pre-sliding hysteresis of every model."
        figure = Figure("friction_models", out / "friction_models.png", caption)
        return Section("Friction models", "", (figure,))


def friction_tour(
    models: dict[str, FrictionModel] | None = None,
    *,
    presliding_range: float = 3e-5,
    speed: float = 1e-5,
    dt: float = 1e-4,
    out: Path | None = None,
) -> FrictionTour:
    """Compute the steady-state curves and a pre-sliding reversal test of each model.

    The reversal path visits ``r, -r, r/2, -r/4, r/2, -r, r`` with ``r =
    presliding_range`` at a constant ``speed`` well below the Stribeck velocity, so
    the inner loop closes inside the outer one: models with non-local memory (GMS)
    return onto the outer curve there (wiping-out); the others do not.

    Parameters
    ----------
    models : dict of str to FrictionModel, optional
        Models to tour; :func:`default_models` if omitted.
    presliding_range : float
        Largest displacement of the reversal path (m), > 0.
    speed : float
        Speed along the reversal path (m/s), > 0.
    dt : float
        Integration step (s), > 0.
    out : pathlib.Path, optional
        Also write ``friction_models.png`` and ``summary.json`` there
        (:meth:`FrictionTour.save`, all or nothing).

    Returns
    -------
    FrictionTour
        Curves and loops, per model.
    """
    models = default_models() if models is None else models
    r = check.positive("presliding_range", presliding_range, "m")
    velocity = np.linspace(-5e-3, 5e-3, 1001)
    path = reversal_path(np.array([r, -r, r / 2, -r / 4, r / 2, -r, r]), speed, dt)
    displacement = np.cumsum(path) * dt
    tour = FrictionTour(
        velocity=velocity,
        steady={name: m.steady_state(velocity) for name, m in models.items()},
        displacement=displacement,
        # static models have no pre-sliding regime: their force just switches sign
        hysteresis={name: response(m, path, dt) for name, m in models.items() if m.n_states},
        parameters={name: repr(m) for name, m in models.items()},
    )
    if out is not None:
        with staged_directory(out) as staged:
            tour.save(staged)
    return tour
