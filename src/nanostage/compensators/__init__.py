"""Friction compensators: each turns the command, the position samples (and, for the
feedforward, the reference) into a friction estimate that the loop feeds forward; each is
built from the nominal stage.

==============================  ======================  ==================================
compensator                     kind                    estimate
==============================  ======================  ==================================
``KalmanFrictionObserver``      ``kalman``              Kalman filter on ``[x, v, F,
                                                        dF/dt]`` (the founding paper),
                                                        constant R
``AdaptiveKalmanObserver``      ``kalman-adaptive``     R scaled with the estimated speed
``ReferenceScaledKalman...``    ``kalman-reference``    R scaled with the reference speed
``MehraKalmanObserver``         ``kalman-mehra``        R by covariance matching (window)
``SageHusaKalmanObserver``      ``kalman-sage-husa``    R by Sage-Husa (forgetting factor)
``DisturbanceObserver``         ``dob``                 ``Q (k_A i - m s^2 y)``, binomial Q
``ExtendedStateObserver``       ``eso``                 linear ESO on ``[x, v, f]`` (ADRC)
``ModelFeedforward``            ``feedforward``         nominal friction model at the
                                                        reference speed + ``m a_ref``
``FeedforwardKalman``           ``feedforward+kalman``  the same + Kalman on the residual
==============================  ======================  ==================================

Every observer's bandwidth is defined one way (:mod:`.bandwidth`); what ``nanostage tune``
may change in each kind is its search space (:mod:`.space`).
"""

from ._base import Compensator, registered
from .config import CompensatorConfig, ObserverConfig, design_for, load_design
from .dob import DisturbanceObserver
from .eso import ExtendedStateObserver
from .feedforward import FeedforwardKalman, ModelFeedforward
from .kalman import (
    AdaptiveKalmanObserver,
    KalmanFrictionObserver,
    MehraKalmanObserver,
    ReferenceScaledKalmanObserver,
    SageHusaKalmanObserver,
)
from .kalman_model import continuous_model, discretize
from .schedules import (
    ConstantR,
    CovarianceMatchingR,
    ReferenceScaledR,
    SageHusaR,
    VelocityScaledR,
)

__all__ = [
    "AdaptiveKalmanObserver",
    "Compensator",
    "CompensatorConfig",
    "ConstantR",
    "CovarianceMatchingR",
    "DisturbanceObserver",
    "ExtendedStateObserver",
    "FeedforwardKalman",
    "KalmanFrictionObserver",
    "MehraKalmanObserver",
    "ModelFeedforward",
    "ObserverConfig",
    "ReferenceScaledKalmanObserver",
    "ReferenceScaledR",
    "SageHusaKalmanObserver",
    "SageHusaR",
    "VelocityScaledR",
    "continuous_model",
    "design_for",
    "discretize",
    "load_design",
    "registered",
]
