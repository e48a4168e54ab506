"""The stage's first structural mode: a second body behind a spring and a damper.

Body 1 (mass ``m1``) is driven by the motor and carries the guides' friction; body 2
(mass ``m2``) is coupled to it by a spring ``k`` and a damper ``c`` and carries the
interferometer mirror (``docs/stage.md`` argues the choice). With ``d = x1 - x2``::

    m1 x1'' = F_motor - F_friction - k d - c d'
    m2 x2'' = k d + c d'

Free-free natural frequency ``w^2 = k (m1 + m2) / (m1 m2) = k / mu``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _validate as check

#: allowed mode frequency (Hz): above 0, below a MHz (far above any sensor rate here)
FREQUENCY_RANGE = (0.0, 1e6)


@dataclass(frozen=True)
class FlexibleMode:
    """A second body (the one the interferometer sees) behind a spring and damper.

    Parameters
    ----------
    frequency : float
        Free-free natural frequency of the two-body system (Hz), in (0, 1e6]:
        ``w^2 = k (m1 + m2) / (m1 m2)``.
    damping : float
        Relative damping ``zeta``, in [0, 1): ``c = 2 zeta w mu`` with
        ``mu = m1 m2 / (m1 + m2)``.
    mass_ratio : float
        ``m2 / (m1 + m2)``, in (0, 1); ``m1 + m2`` is the stage's mass.

    Examples
    --------
    >>> from nanostage import FlexibleMode
    >>> mode = FlexibleMode(frequency=250.0)
    >>> round(mode.stiffness(10.0))  # N/m: (2 pi 250)^2 * 0.2 * 0.8 * 10
    3947842
    """

    frequency: float
    damping: float = 0.02
    mass_ratio: float = 0.2

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(
            self,
            "frequency",
            check.in_range("frequency", self.frequency, *FREQUENCY_RANGE, "Hz", low_open=True),
        )
        set_(
            self,
            "damping",
            check.in_range("damping", self.damping, 0.0, 1.0, high_open=True),
        )
        set_(
            self,
            "mass_ratio",
            check.in_range("mass_ratio", self.mass_ratio, 0.0, 1.0, low_open=True, high_open=True),
        )

    @property
    def omega(self) -> float:
        """Natural angular frequency ``w = 2 pi frequency`` (rad/s)."""
        return 2.0 * math.pi * self.frequency

    def masses(self, total_mass: float) -> tuple[float, float]:
        """The driven body's and the sensed body's masses.

        Parameters
        ----------
        total_mass : float
            ``m1 + m2`` (kg), the stage's mass.

        Returns
        -------
        tuple of float
            ``(m1, m2) = ((1 - mass_ratio) total_mass, mass_ratio total_mass)`` (kg).
        """
        return (1.0 - self.mass_ratio) * total_mass, self.mass_ratio * total_mass

    def reduced_mass(self, total_mass: float) -> float:
        """The reduced mass of the two bodies.

        Parameters
        ----------
        total_mass : float
            ``m1 + m2`` (kg), the stage's mass.

        Returns
        -------
        float
            ``mu = m1 m2 / (m1 + m2)`` (kg).
        """
        return self.mass_ratio * (1.0 - self.mass_ratio) * total_mass

    def stiffness(self, total_mass: float) -> float:
        """The coupling spring.

        Parameters
        ----------
        total_mass : float
            ``m1 + m2`` (kg), the stage's mass.

        Returns
        -------
        float
            ``k = w^2 mu`` (N/m).
        """
        return self.omega**2 * self.reduced_mass(total_mass)

    def damper(self, total_mass: float) -> float:
        """The coupling damper.

        Parameters
        ----------
        total_mass : float
            ``m1 + m2`` (kg), the stage's mass.

        Returns
        -------
        float
            ``c = 2 zeta w mu`` (N s/m).
        """
        return 2.0 * self.damping * self.omega * self.reduced_mass(total_mass)

    def to_dict(self) -> dict[str, float]:
        """The three fields as plain floats.

        Returns
        -------
        dict
            The ``[mode]`` table of a stage TOML, for :meth:`from_dict`.
        """
        return {
            "frequency": self.frequency,
            "damping": self.damping,
            "mass_ratio": self.mass_ratio,
        }

    @classmethod
    def from_dict(cls, data: object) -> FlexibleMode:
        """Build a mode from :meth:`to_dict`'s form, refusing unknown or missing keys.

        Parameters
        ----------
        data : dict
            ``frequency`` (required), ``damping`` and ``mass_ratio`` (optional).

        Returns
        -------
        FlexibleMode
            The validated mode.
        """
        if not isinstance(data, dict):
            raise ValueError(f"mode must be a table, got {type(data).__name__}")
        allowed = ("frequency", "damping", "mass_ratio")
        unknown = sorted(set(data) - set(allowed))
        if unknown:
            raise ValueError(
                f"mode: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(allowed)})"
            )
        if "frequency" not in data:
            raise ValueError("mode: missing key(s) frequency")
        try:
            return cls(**data)
        except ValueError as exc:
            raise ValueError(f"mode: {exc}") from None

    # -- the linear part, for the simulation kernel ------------------------------------
    def continuous(self, total_mass: float) -> tuple[np.ndarray, np.ndarray]:
        """State-space ``(A, B)`` of the two bodies for the state ``(x1, v1, d, d')``.

        ``d = x1 - x2``; the input is the force on body 1 (motor minus friction)::

            v1' = (F - k d - c d') / m1
            d'' = F / m1 - (k d + c d') / mu

        Parameters
        ----------
        total_mass : float
            ``m1 + m2`` (kg), the stage's mass.

        Returns
        -------
        tuple of numpy.ndarray
            ``A`` (4, 4) and ``B`` (4,).
        """
        m1, _ = self.masses(total_mass)
        mu = self.reduced_mass(total_mass)
        k = self.stiffness(total_mass)
        c = self.damper(total_mass)
        a = np.array(
            [
                [0.0, 1.0, 0.0, 0.0],
                [0.0, 0.0, -k / m1, -c / m1],
                [0.0, 0.0, 0.0, 1.0],
                [0.0, 0.0, -k / mu, -c / mu],
            ]
        )
        b = np.array([0.0, 1.0 / m1, 0.0, 1.0 / m1])
        return a, b

    def zoh(self, total_mass: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact discretisation over ``dt`` with the force held (zero-order hold).

        ``[[Ad, Bd], [0, 1]] = expm([[A, B], [0, 0]] dt)`` (Van Loan), with
        :func:`scipy.linalg.expm`.

        Parameters
        ----------
        total_mass : float
            ``m1 + m2`` (kg), the stage's mass.
        dt : float
            Step length (s).

        Returns
        -------
        tuple of numpy.ndarray
            ``(free, clamped)``: ``free`` (4, 4), the rows of ``x1 - x1_old``, ``v1``,
            ``d``, ``d'`` at the end of the step against the columns ``v1``, ``d``,
            ``d'``, ``F`` at its start (``x1`` itself enters with coefficient exactly 1);
            ``clamped`` (2, 2), the transition of ``(d, d')`` with body 1 held at rest
            (``d'' = -(k d + c d') / m2``), used while the guides stick.
        """
        from scipy.linalg import expm

        a, b = self.continuous(total_mass)
        aug = np.zeros((5, 5))
        aug[:4, :4] = a
        aug[:4, 4] = b
        e = expm(aug * dt)
        free = np.empty((4, 4))
        free[:, :3] = e[:4, 1:4]
        free[:, 3] = e[:4, 4]
        # x1 feeds nothing: its own coefficient is 1 and is left out of the table
        _, m2 = self.masses(total_mass)
        k = self.stiffness(total_mass)
        c = self.damper(total_mass)
        clamped = expm(np.array([[0.0, 1.0], [-k / m2, -c / m2]]) * dt)
        return free, clamped

    def transfer_function(self, total_mass: float) -> tuple[np.ndarray, np.ndarray]:
        """Continuous ``X2(s) / F(s)``, force on body 1 to the sensed body's position.

        ``(c s + k) / (s^2 (m1 m2 s^2 + (m1 + m2)(c s + k)))``: the mass line
        ``1 / (M s^2)`` at low frequency, a resonance at ``w`` and no anti-resonance.

        Parameters
        ----------
        total_mass : float
            ``m1 + m2`` (kg), the stage's mass.

        Returns
        -------
        tuple of numpy.ndarray
            Numerator and denominator coefficients, highest power first.
        """
        m1, m2 = self.masses(total_mass)
        k = self.stiffness(total_mass)
        c = self.damper(total_mass)
        num = np.array([c, k])
        den = np.array([m1 * m2, total_mass * c, total_mass * k, 0.0, 0.0])
        return num, den
