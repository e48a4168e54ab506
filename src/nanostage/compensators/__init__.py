"""The Kalman-filter friction observer and its measurement-variance schedules."""

from .config import ObserverConfig
from .kalman import KalmanFrictionObserver, continuous_model, discretize
from .schedules import ConstantR, VelocityScaledR

__all__ = [
    "ConstantR",
    "KalmanFrictionObserver",
    "ObserverConfig",
    "VelocityScaledR",
    "continuous_model",
    "discretize",
]
