"""The interface every friction model offers to the rest of nanostage."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np


class FrictionModel(ABC):
    """Base of the friction models; each subclass is a frozen, validated dataclass.

    Sign convention: ``F`` is the friction force acting on the slider, taken positive
    in the direction of motion it opposes, so the plant reads ``m dv/dt = k_A i - F``.
    In steady sliding ``F`` has the sign of the velocity.

    A model exposes what the compiled loops need: ``code`` (which kernel steps it),
    ``pack()`` (its parameters as one float64 array, SI units) and ``n_states`` (the
    length of its internal state vector, zero at rest). Defining a subclass with a
    ``code`` registers it under its class name (:meth:`registered`), the name TOML files
    use.
    """

    code: ClassVar[int]
    _registry: ClassVar[dict[str, type[FrictionModel]]] = {}

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        if "code" not in cls.__dict__:  # an intermediate base, not a model
            return
        from . import _kernels  # the kernel package imports no model module

        if cls.code not in _kernels.CODES:
            raise TypeError(
                f"{cls.__name__}.code must be one of the kernel codes {_kernels.CODES}, "
                f"got {cls.code!r}"
            )
        FrictionModel._registry[cls.__name__] = cls

    @property
    @abstractmethod
    def n_states(self) -> int:
        """Length of the internal state vector."""

    @abstractmethod
    def pack(self) -> np.ndarray:
        """Parameters as a contiguous float64 array in the kernel's layout (SI units)."""

    @abstractmethod
    def steady_state(self, velocity: np.ndarray | float) -> np.ndarray:
        """Friction force in steady sliding at constant velocity, vectorised.

        Parameters
        ----------
        velocity : array_like
            Constant sliding velocity (m/s).

        Returns
        -------
        numpy.ndarray
            Friction force (N), same shape as ``velocity``.
        """

    @staticmethod
    def registered() -> dict[str, type[FrictionModel]]:
        """The model classes by name, in the order they were defined.

        Returns
        -------
        dict
            ``{class name: class}``; defining a subclass with a ``code`` registers it.
        """
        return dict(FrictionModel._registry)

    def initial_state(self) -> np.ndarray:
        """State at rest with no pre-sliding deflection (all zeros)."""
        return np.zeros(self.n_states)
