"""The Stribeck curve shared by the Stribeck, LuGre, elasto-plastic and GMS models."""

from __future__ import annotations

import numpy as np

from .. import _validate as check


def stribeck_curve(
    velocity: np.ndarray | float,
    coulomb_force: float,
    static_force: float,
    stribeck_velocity: float,
    exponent: float,
) -> np.ndarray:
    """Magnitude of the steady-state sliding friction, without viscous part.

    ``g(v) = Fc + (Fs - Fc) exp(-|v/vs|**delta)``

    Parameters
    ----------
    velocity : array_like
        Sliding velocity ``v`` (m/s).
    coulomb_force : float
        Coulomb force ``Fc`` (N).
    static_force : float
        Static (stiction) force ``Fs`` (N), ``Fs >= Fc``.
    stribeck_velocity : float
        Stribeck velocity ``vs`` (m/s).
    exponent : float
        Stribeck exponent ``delta`` (dimensionless).

    Returns
    -------
    numpy.ndarray
        ``g(v)`` in N, same shape as ``velocity``.

    References
    ----------
    .. [1] C. Canudas de Wit, H. Olsson, K. J. Astrom, P. Lischinsky, "A new model for
       control of systems with friction", IEEE TAC 40(3), 1995, eq. (4).
    .. [2] B. Armstrong-Helouvry, P. Dupont, C. Canudas de Wit, "A survey of models,
       analysis tools and compensation methods for the control of machines with
       friction", Automatica 30(7), 1994.
    """
    v = np.asarray(velocity, dtype=np.float64)
    return coulomb_force + (static_force - coulomb_force) * np.exp(
        -(np.abs(v / stribeck_velocity) ** exponent)
    )


def check_stribeck(model: object) -> None:
    """Validate the four Stribeck-curve fields of ``model`` (``Fc > 0``, ``Fs >= Fc``,
    ``vs > 0``, ``0 < delta <= 10``) and store them as floats on the frozen instance."""
    set_ = object.__setattr__
    fc = check.positive("coulomb_force", model.coulomb_force, "N")
    fs = check.finite("static_force", model.static_force, "N")
    if fs < fc:
        raise ValueError(f"static_force must be >= coulomb_force ({fc!r} N), got {fs!r}")
    set_(model, "coulomb_force", fc)
    set_(model, "static_force", fs)
    set_(
        model,
        "stribeck_velocity",
        check.positive("stribeck_velocity", model.stribeck_velocity, "m/s"),
    )
    set_(
        model,
        "stribeck_exponent",
        check.in_range("stribeck_exponent", model.stribeck_exponent, 0.0, 10.0, low_open=True),
    )


class StribeckSliding:
    """Steady state shared by the models that slide on the Stribeck curve.

    For a model with the fields ``coulomb_force``, ``static_force``, ``stribeck_velocity``,
    ``stribeck_exponent`` and ``viscous_coefficient`` (Stribeck, LuGre, elasto-plastic,
    GMS): in steady sliding every internal state has settled, leaving
    ``F = sgn(v) g(v) + sigma2 v``.
    """

    def steady_state(self, velocity: np.ndarray | float) -> np.ndarray:
        """Steady-state friction ``sgn(v) g(v) + sigma2 v``; 0 at ``v = 0``.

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
        g = stribeck_curve(
            v,
            self.coulomb_force,
            self.static_force,
            self.stribeck_velocity,
            self.stribeck_exponent,
        )
        return np.sign(v) * g + self.viscous_coefficient * v
