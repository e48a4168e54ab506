"""The interface every friction compensator offers to the compiled loop."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from . import _kernels

if TYPE_CHECKING:  # pragma: no cover
    from ..stage import Stage


class Compensator(ABC):
    """Base of the friction compensators; each subclass is a frozen, validated dataclass.

    A compensator runs on the controller side of the loop, once per control period: from
    the command applied over the previous period and the latest position sample it
    estimates the friction force ``F_hat`` (N), and the loop feeds ``F_hat / k_A`` forward,
    with ``k_A`` the compensator's own (nominal) force constant. It is built from a nominal
    stage and never sees the simulated plant.

    A subclass names its kernel (``code``, a constant of
    :mod:`nanostage.compensators._kernels`) and its registry ``kind`` (the name in TOML
    files and on the command line), and gives the kernel its parameters and initial state
    with :meth:`pack`. Defining a subclass registers it (:func:`registered`).
    """

    code: ClassVar[int]
    kind: ClassVar[str]
    #: the kernel reads the reference's velocity and acceleration (the loop evaluates
    #: them only for such a compensator)
    uses_reference: ClassVar[bool] = False
    _registry: ClassVar[dict[str, type[Compensator]]] = {}

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        if "kind" not in cls.__dict__:  # an intermediate base, not a compensator
            return
        if cls.code not in _kernels.CODES or cls.code == _kernels.NONE:
            raise TypeError(
                f"{cls.__name__}.code must be one of the kernel codes "
                f"{sorted(set(_kernels.CODES) - {_kernels.NONE})}, got {cls.code!r}"
            )
        if cls.kind in Compensator._registry:
            raise TypeError(f"compensator kind {cls.kind!r} is registered twice")
        Compensator._registry[cls.kind] = cls

    #: nominal force constant ``k_A`` (N/A) the estimate is divided by
    force_constant: float
    #: control period (s) the compensator is discretised at
    period: float

    @classmethod
    @abstractmethod
    def for_stage(cls, stage: Stage) -> Compensator:
        """The kind's default design for a nominal stage.

        Parameters
        ----------
        stage : Stage
            The nominal model (mass, force constant, control rate); never the plant.

        Returns
        -------
        Compensator
            The compensator.
        """

    @abstractmethod
    def pack(self, initial_position: float) -> tuple[int, np.ndarray, np.ndarray]:
        """Kernel code, parameters and initial state for a run starting at rest.

        Parameters
        ----------
        initial_position : float
            Position (m) of the slider at the start of the run (the reference's first
            sample), known to the controller.

        Returns
        -------
        code : int
            Which kernel steps it.
        params : numpy.ndarray
            Contiguous float64 parameters in the kernel's layout.
        state : numpy.ndarray
            Contiguous float64 initial state, advanced in place by the kernel.
        """


def registered() -> dict[str, type[Compensator]]:
    """The compensator classes by ``kind``, in the order they were defined.

    Returns
    -------
    dict
        ``{kind: class}``.
    """
    return dict(Compensator._registry)


def pack_none() -> tuple[int, np.ndarray, np.ndarray]:
    """Kernel code, parameters and state of "no compensator" (``F_hat = 0``).

    Returns
    -------
    tuple
        ``(NONE, empty, empty)``.
    """
    return _kernels.NONE, np.zeros(0), np.zeros(0)
