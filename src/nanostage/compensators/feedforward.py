"""Model-based feedforward: the nominal friction model and the inertia, predicted from the
reference; optionally with the Kalman friction observer on what the model misses."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from .. import _validate as check
from ..friction import FrictionModel
from . import _kernels
from ._base import Compensator
from .kalman import KalmanFrictionObserver

if TYPE_CHECKING:  # pragma: no cover
    from ..stage import Stage


@dataclass(frozen=True, eq=False)
class ModelFeedforward(Compensator):
    """Friction and inertia feedforward from the reference.

    ``i_ff,k = (F_model(v_ref) + m a_ref,k) / k_A``: the nominal friction model (any of
    :mod:`nanostage.friction`, e.g. the LuGre or GMS model ``nanostage identify`` writes
    into stage.toml) is run at the reference velocity, its state advanced over each
    control period with the velocity held (the models' prescribed-velocity mode); the
    reference's velocity and acceleration are exact (the trajectory's closed form at
    the control instant). Nothing is measured: the friction it cannot predict (model
    error, pre-sliding of a reversal the reference does not make) is left to the PID.
    Canudas de Wit et al. (1995, section 5) use LuGre this way with an observer of the
    bristle state; here the state is open loop.

    Parameters
    ----------
    mass : float
        Nominal mass (kg), > 0.
    force_constant : float
        Nominal ``k_A`` (N/A), > 0.
    period : float
        Control period (s), > 0.
    friction : FrictionModel
        The nominal friction model.
    inertia : bool
        Add ``m a_ref`` (default True).

    References
    ----------
    .. [1] C. Canudas de Wit, H. Olsson, K. J. Astrom, P. Lischinsky, "A new model for
       control of systems with friction", IEEE Trans. Autom. Control 40(3), 1995.
    .. [2] B. Armstrong-Helouvry, P. Dupont, C. Canudas de Wit, "A survey of models,
       analysis tools and compensation methods for the control of machines with
       friction", Automatica 30(7), 1083-1138, 1994 (model-based feedforward).
    """

    code: ClassVar[int] = _kernels.FEEDFORWARD
    kind: ClassVar[str] = "feedforward"
    uses_reference: ClassVar[bool] = True

    mass: float
    force_constant: float
    period: float
    friction: FrictionModel
    inertia: bool = True

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "mass", check.positive("mass", self.mass, "kg"))
        set_(self, "force_constant", check.positive("force_constant", self.force_constant, "N/A"))
        set_(self, "period", check.positive("period", self.period, "s"))
        if not isinstance(self.friction, FrictionModel):
            raise ValueError(
                f"friction must be a nanostage.friction model, got {type(self.friction).__name__}"
            )
        if not isinstance(self.inertia, bool):
            raise ValueError(f"inertia must be True or False, got {self.inertia!r}")

    @property
    def observer(self) -> KalmanFrictionObserver | None:
        """The Kalman observer on the residual (None here)."""
        return None

    @classmethod
    def for_stage(cls, stage: Stage) -> ModelFeedforward:
        """Friction model and mass of the nominal ``stage``, with the inertia term.

        Parameters
        ----------
        stage : Stage
            The nominal model (its ``friction`` is the predicted friction).

        Returns
        -------
        ModelFeedforward
            The feedforward.
        """
        return cls(stage.mass, stage.force_constant, stage.control_period, stage.friction)

    def pack(self, initial_position: float = 0.0) -> tuple[int, np.ndarray, np.ndarray]:
        """Kernel code, flat parameters and state (layout of
        :mod:`nanostage.compensators._kernels.feedforward`).

        Parameters
        ----------
        initial_position : float
            Position (m) at the start of the run (used by the observer on the residual).

        Returns
        -------
        code : int
            ``_kernels.FEEDFORWARD``.
        params, state : numpy.ndarray
            Contiguous float64 arrays.
        """
        check.finite("initial_position", initial_position, "m")
        fp = np.ascontiguousarray(self.friction.pack(), dtype=np.float64)
        fs = np.array(self.friction.initial_state(), dtype=np.float64)
        head = [
            self.force_constant,
            self.mass,
            self.period,
            float(self.friction.code),
            float(fp.size),
            float(fs.size),
            0.0 if self.observer is None else 1.0,
            1.0 if self.inertia else 0.0,
        ]
        kp = np.zeros(0)
        ks = np.zeros(0)
        if self.observer is not None:
            _, kp, ks = self.observer.pack(initial_position)
        params = np.concatenate((head, fp, kp))
        state = np.concatenate(([0.0], fs, ks))
        return self.code, params, state


@dataclass(frozen=True, eq=False)
class FeedforwardKalman(ModelFeedforward):
    """:class:`ModelFeedforward` plus the Kalman friction observer on the residual.

    The observer estimates ``F - F_model`` (its input is the applied current less the
    model friction's share, ``u_{k-1} - F_model,k-1 / k_A``) and its estimate is added
    to the feedforward: the model carries the friction it predicts, the observer what
    the model misses.

    Parameters
    ----------
    mass, force_constant, period : float
        As :class:`ModelFeedforward`.
    friction : FrictionModel
        As :class:`ModelFeedforward`.
    inertia : bool
        As :class:`ModelFeedforward`.
    kalman : KalmanFrictionObserver, optional
        The residual's observer; the paper's tuning if omitted.
    """

    kind: ClassVar[str] = "feedforward+kalman"

    kalman: KalmanFrictionObserver | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.kalman is None:
            obs = KalmanFrictionObserver(
                self.mass,
                self.force_constant,
                self.period,
                Q=np.array([1e-16, 1e2, 1e17, 1e2]),
                R=1e9,
            )
            object.__setattr__(self, "kalman", obs)
        if not isinstance(self.kalman, KalmanFrictionObserver):
            raise ValueError(
                f"kalman must be a KalmanFrictionObserver, got {type(self.kalman).__name__}"
            )
        if abs(self.kalman.period - self.period) > 1e-12 * self.period:
            raise ValueError(
                f"kalman period must equal period ({self.period!r} s), got {self.kalman.period!r}"
            )

    @property
    def observer(self) -> KalmanFrictionObserver | None:
        """The Kalman observer on the residual."""
        return self.kalman

    @classmethod
    def for_stage(cls, stage: Stage) -> FeedforwardKalman:
        """The nominal friction model and mass, the paper's observer on the residual.

        Parameters
        ----------
        stage : Stage
            The nominal model.

        Returns
        -------
        FeedforwardKalman
            The compensator.
        """
        return cls(
            stage.mass,
            stage.force_constant,
            stage.control_period,
            stage.friction,
            kalman=KalmanFrictionObserver.paper(stage),
        )
