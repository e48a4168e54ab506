"""Identification of mass and friction from measured logs.

- :func:`estimate`: velocity and friction per sample of a log, from the friction observer
  and the RTS smoother (:class:`FrictionEstimate`), with the observer tuned from the log
  by :func:`tune_observer` unless a tuning is given;
- :func:`idim_ls`: inverse-dynamic least squares for mass, viscous and Coulomb friction
  and a force offset, with velocity and acceleration from a zero-phase filtered position;
- :func:`fit_stribeck`, :func:`fit_lugre`, :func:`fit_gms`: bounded nonlinear fits to the
  friction of a :class:`FrictionEstimate`;
- :func:`inverse_dynamics`: cross-validation on a second log (predicted vs measured force);
- :func:`identify`: all of it, with :meth:`Identification.stage` for ``stage.toml``.
"""

from ._log_stats import position_noise_std, position_resolution
from .crossval import Validation, inverse_dynamics
from .dynamic_fits import fit_gms, fit_lugre
from .estimate import FrictionEstimate, estimate
from .fit_result import MODELS, FitResult, from_idim
from .idim import (
    IDIMResult,
    acceleration_snr,
    default_cutoff,
    excitation_bandwidth,
    idim_ls,
    zero_phase_derivatives,
)
from .observer_tuning import ObserverTuning, tune_observer
from .pipeline import Identification, identify, report_markdown
from .smoother import SmootherResult, kalman_filter, rts_smoother
from .stribeck_fit import fit_stribeck

__all__ = [
    "MODELS",
    "FitResult",
    "FrictionEstimate",
    "IDIMResult",
    "Identification",
    "ObserverTuning",
    "SmootherResult",
    "Validation",
    "acceleration_snr",
    "default_cutoff",
    "estimate",
    "excitation_bandwidth",
    "fit_gms",
    "fit_lugre",
    "fit_stribeck",
    "from_idim",
    "identify",
    "idim_ls",
    "inverse_dynamics",
    "kalman_filter",
    "position_noise_std",
    "position_resolution",
    "report_markdown",
    "rts_smoother",
    "tune_observer",
    "zero_phase_derivatives",
]
