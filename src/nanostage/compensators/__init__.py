"""Friction compensators: each turns the command and the position samples into a friction
estimate that the loop feeds forward; each is built from the nominal stage.

=========================  ============  ===============================================
compensator                kind          estimate
=========================  ============  ===============================================
``KalmanFrictionObserver``  ``kalman``    Kalman filter on ``[x, v, F, dF/dt]`` (the
                                         founding paper), constant or velocity-scaled R
=========================  ============  ===============================================
"""

from ._base import Compensator, registered
from .config import ObserverConfig
from .kalman import KalmanFrictionObserver
from .kalman_model import continuous_model, discretize
from .schedules import ConstantR, VelocityScaledR

__all__ = [
    "Compensator",
    "ConstantR",
    "KalmanFrictionObserver",
    "ObserverConfig",
    "VelocityScaledR",
    "continuous_model",
    "discretize",
    "registered",
]
