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

import importlib
from typing import Any

# Public names load on first use (PEP 562): `import nanostage` and the command line start
# without numba, scipy or matplotlib, and the command line can install its signal
# handlers before any heavy import.
_SUBPACKAGES = (
    "compensators",
    "control",
    "friction",
    "identify",
    "metrics",
    "sim",
    "studies",
    "trajectory",
)
_NAMES = {
    "ConstantR": "compensators",
    "KalmanFrictionObserver": "compensators",
    "VelocityScaledR": "compensators",
    "PID": "control",
    "estimate": "identify.estimate",
    "nrmse": "metrics",
    "peak": "metrics",
    "rms": "metrics",
    "SimulationResult": "sim",
    "simulate": "sim",
    "FlexibleMode": "mode",
    "Stage": "stage",
    "reproduce": "studies",
    "tune": "studies.tune",
    "Trajectory": "trajectory",
    "point_to_point": "trajectory",
    "sine": "trajectory",
}


def __getattr__(name: str) -> Any:
    if name == "__version__":  # importlib.metadata costs ~40 ms: only when asked
        from ._version import __version__

        return __version__
    if name in _SUBPACKAGES:
        return importlib.import_module(f"{__name__}.{name}")
    if name in _NAMES:
        value = getattr(importlib.import_module(f"{__name__}.{_NAMES[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "PID",
    "ConstantR",
    "FlexibleMode",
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
