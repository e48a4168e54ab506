"""A tour of the friction models: steady-state curves and pre-sliding hysteresis."""

from .figures import plot_friction_tour
from .tour import FrictionTour, default_models, friction_tour, reversal_path

__all__ = ["FrictionTour", "default_models", "friction_tour", "plot_friction_tour", "reversal_path"]
