"""nanostage: precision motion control of friction-dominated positioning stages.

Subpackages
-----------
friction
    Friction models (Coulomb, Stribeck, Dahl, LuGre, elasto-plastic, GMS) with compiled
    steps, steady-state curves and offline responses.
trajectory
    Reference trajectories: sines and time-optimal jerk-limited point-to-point moves.
metrics
    Tracking-error figures, among them the founding paper's NRMSE.
control
    The discrete (nonlinear) PID and its tuning rule.
compensators
    Friction compensators fed forward in the loop (the Kalman friction observer and its
    R schedules first), built from the nominal stage.
sim
    The compiled multirate closed loop (``simulate``) and its result.
studies
    One folder per study (the founding paper's, constant R at speed, the friction tour,
    observer tuning), each with its figures and report section; ``reproduce`` runs the
    paper's and the constant-R study and writes their files, ``tune`` searches Q and R.
identify
    Mass and friction from measured logs: IDIM-LS, Stribeck/LuGre/GMS fits,
    cross-validation (``estimate`` runs the observer and the RTS smoother over a log).
"""

from . import compensators, control, friction, identify, metrics, studies, trajectory
from ._version import __version__
from .compensators import ConstantR, KalmanFrictionObserver, VelocityScaledR
from .control import PID
from .identify.estimate import estimate
from .metrics import nrmse, peak, rms
from .sim import SimulationResult, simulate
from .stage import Stage
from .studies import reproduce
from .studies.tune import tune
from .trajectory import Trajectory, point_to_point, sine

__all__ = [
    "PID",
    "ConstantR",
    "KalmanFrictionObserver",
    "SimulationResult",
    "Stage",
    "Trajectory",
    "VelocityScaledR",
    "__version__",
    "compensators",
    "control",
    "estimate",
    "friction",
    "identify",
    "metrics",
    "nrmse",
    "peak",
    "point_to_point",
    "reproduce",
    "rms",
    "simulate",
    "sine",
    "studies",
    "trajectory",
    "tune",
]
