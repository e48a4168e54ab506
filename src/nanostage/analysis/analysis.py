"""The loops of one controller on a nominal stage: the PID alone and with its compensator
(for a velocity-scaled R, one loop per frozen speed), as one result object."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import _validate as check
from .controllers import frozen_at_speed
from .loop import analyze_loop
from .result import METRICS, LoopAnalysis

if TYPE_CHECKING:  # pragma: no cover
    from ..compensators import Compensator
    from ..control import PID
    from ..stage import Stage

#: speeds (m/s) at which a velocity-scaled R is frozen by default: at rest (reversals,
#: pre-sliding), where the paper's law has doubled R, and the paper's 0.4 mm/s move
DEFAULT_SPEEDS = (0.0, 2e-5, 4e-4)


def loop_label(compensator: Compensator | None, speed: float | None = None) -> str:
    """The name of a loop: ``pid``, ``pid+kf`` (constant R), ``pid+kf-adaptive @ 0.4
    mm/s`` (velocity-scaled R, kinds ``kalman`` and ``kalman-adaptive``), ``pid+<kind>``
    for another kind (``pid+dob``, ``pid+kalman-mehra``, ...), with `` @ <speed> mm/s``
    where its form is frozen at a speed (``pid+kalman-reference @ 0.4 mm/s``).

    Parameters
    ----------
    compensator : Compensator or None
        The loop's compensator (None: the PID alone).
    speed : float, optional
        Speed (m/s) a velocity-scaled R is frozen at.

    Returns
    -------
    str
        The label.
    """
    if compensator is None:
        return "pid"
    at = f" @ {1e3 * (speed or 0.0):g} mm/s"
    frozen = frozen_at_speed(compensator)
    if compensator.kind in ("kalman", "kalman-adaptive") and frozen:
        return "pid+kf-adaptive" + at
    if compensator.kind == "kalman":
        return "pid+kf"
    return f"pid+{compensator.kind}" + (at if frozen else "")


@dataclass(frozen=True, eq=False)
class Analysis:
    """The analysed loops of one PID (and compensator) on a nominal stage.

    Parameters
    ----------
    stage : Stage
        The nominal stage the loops were built on.
    pid : PID
        The feedback controller.
    compensator : Compensator, tuple of Compensator or None
        The compensator of the loops after the first (a tuple when several were
        analysed, in their order).
    loops : tuple of LoopAnalysis
        ``pid`` first, then the compensated loop(s).
    friction_stiffness : float
        Pre-sliding stiffness in the plant model (N/m; 0: friction left out).
    """

    stage: Any
    pid: Any
    compensator: Any
    loops: tuple[LoopAnalysis, ...]
    friction_stiffness: float = 0.0

    def __getitem__(self, label: str) -> LoopAnalysis:
        """The loop named ``label`` (``analysis["pid+kf"]``)."""
        for loop in self.loops:
            if loop.label == label:
                return loop
        raise KeyError(f"no loop {label!r} (have: {', '.join(self.labels)})")

    @property
    def labels(self) -> tuple[str, ...]:
        """The loops' names, in order."""
        return tuple(loop.label for loop in self.loops)

    def to_dict(self) -> dict[str, Any]:
        """The contents of ``analysis.json``: per loop its metrics, and what was analysed.

        Returns
        -------
        dict
            JSON-ready: ``loops`` (label -> :meth:`LoopAnalysis.metrics`, the keys of
            :data:`~nanostage.analysis.loop.METRICS` first), ``controller``, ``observer``,
            ``plant_model``.
        """
        pid = self.pid
        comp = self.compensator
        return {
            "metrics": list(METRICS),
            "loops": {loop.label: loop.metrics() for loop in self.loops},
            "controller": {
                "kp": pid.kp,
                "ki": pid.ki,
                "kd": pid.kd,
                "derivative_cutoff_hz": pid.derivative_cutoff_hz,
            },
            "observer": None
            if comp is None
            else ([c.kind for c in comp] if isinstance(comp, tuple) else comp.kind),
            "plant_model": {
                "mode": None if self.stage.mode is None else self.stage.mode.to_dict(),
                "measurement_delay_samples": self.stage.measurement_delay,
                "command_delay_periods": self.stage.command_delay,
                "friction_stiffness_n_per_m": self.friction_stiffness,
                "control_rate_hz": self.stage.control_rate,
            },
        }


def analyze(
    stage: Stage,
    pid: PID,
    compensator: Compensator | Sequence[Compensator] | None = None,
    *,
    speeds: Sequence[float] | None = None,
    frequency_hz: np.ndarray | None = None,
    friction_stiffness: float = 0.0,
) -> Analysis:
    """The PID alone and with ``compensator`` (or each of several) on the nominal
    ``stage``, analysed.

    Parameters
    ----------
    stage : Stage
        The nominal stage (never the simulated plant).
    pid : PID
        The feedback controller.
    compensator : Compensator or sequence of Compensator, optional
        Its linear form must be registered
        (:func:`~nanostage.analysis.compensator_system`). Several: one loop each (their
        labels, :func:`loop_label`, must differ).
    speeds : sequence of float, optional
        Speeds (m/s, >= 0) at which a velocity- or reference-scaled R is frozen, one loop
        each; :data:`DEFAULT_SPEEDS` if omitted. Ignored for a form without a speed.
    frequency_hz : array_like, optional
        The grid (Hz); see :func:`~nanostage.analysis.analyze_loop`.
    friction_stiffness : float
        Pre-sliding stiffness of the friction (N/m), 0 to leave the friction out.

    Returns
    -------
    Analysis
        The loops, ``pid`` first.

    Examples
    --------
    >>> from nanostage import PID, KalmanFrictionObserver, Stage
    >>> from nanostage.analysis import analyze
    >>> stage = Stage.default()
    >>> result = analyze(stage, PID.for_stage(stage), KalmanFrictionObserver.paper(stage))
    >>> result.labels
    ('pid', 'pid+kf')
    """
    kw = {"frequency_hz": frequency_hz, "friction_stiffness": friction_stiffness}
    loops = [analyze_loop(stage, pid, None, label="pid", **kw)]
    several = compensator is not None and not hasattr(compensator, "pack")
    comps = tuple(compensator) if several else (() if compensator is None else (compensator,))
    for comp in comps:
        frozen = frozen_at_speed(comp)
        chosen = (DEFAULT_SPEEDS if speeds is None else tuple(speeds)) if frozen else (0.0,)
        for v in chosen:
            v = check.nonnegative("speeds", v, "m/s")
            label = loop_label(comp, v)
            if any(loop.label == label for loop in loops):
                raise ValueError(f"compensator loops must be named apart, got {label!r} twice")
            loops.append(analyze_loop(stage, pid, comp, label=label, speed=v, **kw))
    kept = comps if several else compensator
    return Analysis(stage, pid, kept, tuple(loops), float(friction_stiffness))
