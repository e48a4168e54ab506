"""What every run shares: validation, packing, the chunk step and the run's verdict."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validate as check
from ..compensators import Compensator
from ..compensators import _kernels as compensator_kernels
from ..compensators._base import pack_none
from ..control import PID, pid_init
from ..friction import _kernels as friction_kernels
from ..stage import Stage
from ..trajectory import Trajectory
from . import _loop
from .verdicts import reversal_threshold

#: the run stops as diverged when the error exceeds this (m) ...
RUNAWAY_MIN = 1e-3
#: ... or this many times the reference's range, whichever is larger
RUNAWAY_FACTOR = 10.0
#: consecutive time at the current limit that marks a run as saturated (s)
SATURATION_TIME = 0.1


def control_samples(reference: Trajectory, control_rate: float, duration: float | None) -> int:
    """Control periods of a run: the instants ``k / control_rate`` up to ``duration``.

    ``duration`` defaults to the reference's last sample time ``reference.t[-1]``.
    """
    end = float(reference.t[-1]) if duration is None else duration
    n = math.floor(end * control_rate * (1 + 1e-12)) + 1
    if n < 2:
        raise ValueError(
            f"reference must span at least one control period ({1 / control_rate:g} s), "
            f"got {end!r} s"
        )
    return n


def _on_samples(reference: Trajectory, t: np.ndarray, k0: int, k1: int) -> bool:
    """Whether the instants ``t`` are the reference's samples ``k0 .. k1 - 1``."""
    return k1 <= reference.t.size and np.array_equal(reference.t[k0:k1], t)


def reference_chunk(reference: Trajectory, control_rate: float, k0: int, k1: int) -> np.ndarray:
    """Reference positions at the control instants ``k / control_rate``, ``k0 <= k < k1``.

    Where those instants are the reference's own samples (a reference sampled at the
    control rate, as every command builds it), the stored samples: the generators store
    their closed form's values there (``Trajectory.at`` would evaluate the same four
    signals again, the position alone being used).
    """
    t = np.arange(k0, k1) / control_rate
    if _on_samples(reference, t, k0, k1):
        return np.ascontiguousarray(reference.position[k0:k1])
    return reference.at(t)[0]


@dataclass
class Run:
    """A validated, packed run, advanced chunk by chunk by :meth:`step`."""

    plant: Stage
    n: int
    period: float
    threshold: float
    sp: np.ndarray
    friction: tuple
    pid: tuple
    compensator: tuple
    rng: Any
    limits: tuple
    carry: np.ndarray
    seed: int
    observer: str
    reference: Trajectory | None = None
    uses_reference: bool = False
    done: int = 0
    status: int = _loop.OK
    saturated: int = 0

    def step(self, ref: np.ndarray) -> np.ndarray:
        """Run the next ``ref.size`` periods; the trace rows done (fewer if it stopped)."""
        # every column of every row done is written by the loop
        trace = np.empty((ref.size, _loop.N_TRACE))
        status, n_done, n_sat = _loop.closed_loop(
            self.sp,
            self.friction,
            self.pid,
            self.compensator,
            ref,
            self.derivatives(ref.size),
            self.rng,
            self.limits,
            trace,
            self.carry,
        )
        self.done += n_done
        self.status = status
        self.saturated = n_sat
        return trace if n_done == ref.size else trace[:n_done]

    def derivatives(self, size: int) -> np.ndarray:
        """Reference velocity and acceleration at the next ``size`` control instants,
        ``(size, 2)``: from the trajectory's exact evaluator for a compensator that reads
        them, zeros otherwise."""
        if not self.uses_reference or self.reference is None:
            return np.zeros((size, 2))
        k0, k1 = self.done, self.done + size
        t = np.arange(k0, k1) / self.plant.control_rate
        ref = self.reference
        if _on_samples(ref, t, k0, k1):
            v, a = ref.velocity[k0:k1], ref.acceleration[k0:k1]
        else:
            _, v, a, _ = ref.at(t)
        return np.ascontiguousarray(np.column_stack((v, a)))

    @property
    def finished(self) -> bool:
        """True once every period ran or the run stopped (diverged)."""
        return self.done >= self.n or self.status in (_loop.DIVERGED, _loop.INTEGRATION)

    @property
    def stable(self) -> bool:
        """The loop neither diverged nor stayed saturated."""
        return self.status == _loop.OK

    def reason(self) -> str:
        """Why the run is not stable ("" when it is)."""
        t_end = (self.done - 1) * self.period
        if self.status == _loop.DIVERGED:
            return f"diverged at t = {t_end:.4f} s (non-finite state or runaway error)"
        if self.status == _loop.INTEGRATION:
            dt = 1.0 / (self.plant.sensor_rate * self.plant.substeps)
            return (
                f"the plant integration diverged: raise substeps (now "
                f"{self.plant.substeps}, at most 1000; at t = {t_end:.4f} s the slider's "
                f"velocity alternated in sign and grew over consecutive substeps of "
                f"{dt:.3g} s)"
            )
        if self.status == _loop.SATURATED:
            return f"current saturated for more than {SATURATION_TIME:g} s"
        return ""

    def metadata(self) -> dict[str, Any]:
        """What was run: the seed and the observer kind."""
        return {"seed": self.seed, "observer": self.observer}


def prepare(
    plant: Stage,
    reference: Trajectory,
    controller: PID,
    compensator: Compensator | None,
    seed: int,
    n: int,
    ref0: float,
    ref_range: float,
) -> Run:
    """Validate the parts of a run of ``n`` periods and pack them into a :class:`Run`."""
    if not isinstance(plant, Stage):
        raise ValueError(f"plant must be a nanostage.Stage, got {type(plant).__name__}")
    if not isinstance(controller, PID):
        raise ValueError(f"controller must be a nanostage.PID, got {type(controller).__name__}")
    if compensator is not None:
        if not isinstance(compensator, Compensator):
            raise ValueError(
                "compensator must be a nanostage.compensators.Compensator or None, "
                f"got {type(compensator).__name__}"
            )
        if abs(compensator.period - plant.control_period) > 1e-12 * plant.control_period:
            raise ValueError(
                f"compensator period must equal the plant's control period "
                f"({plant.control_period!r} s), got {compensator.period!r}"
            )
    friction = plant.friction
    if friction.code not in friction_kernels.CODES:
        raise ValueError(
            f"friction model {type(friction).__name__} has kernel code {friction.code!r}, "
            f"not one of {friction_kernels.CODES}"
        )
    seed = check.integer("seed", seed, 0, 2**32 - 1)
    T = plant.control_period
    if compensator is None:
        packed = pack_none()
    else:
        packed = compensator.pack(ref0)
        if packed[0] not in compensator_kernels.CODES:
            raise ValueError(
                f"compensator {type(compensator).__name__} packs kernel code {packed[0]!r}, "
                f"not one of {compensator_kernels.CODES}"
            )
    sp = plant.pack()
    return Run(
        plant=plant,
        n=n,
        period=T,
        threshold=reversal_threshold(plant.sensor_noise, plant.sensor_resolution, ref_range),
        sp=sp,
        friction=(friction.code, friction.pack(), friction.initial_state()),
        pid=(controller.pack(T), pid_init(), controller.output_limit),
        compensator=packed,
        rng=np.random.default_rng(seed),
        limits=(max(RUNAWAY_MIN, RUNAWAY_FACTOR * ref_range), max(1, round(SATURATION_TIME / T))),
        carry=_loop.loop_init(sp, ref0),
        seed=seed,
        observer="none" if compensator is None else compensator.kind,
        reference=reference,
        uses_reference=compensator is not None and compensator.uses_reference,
    )


def check_reference(reference: Any) -> None:
    """Refuse anything but a :class:`~nanostage.trajectory.Trajectory`."""
    if not isinstance(reference, Trajectory):
        raise ValueError(
            f"reference must be a nanostage.Trajectory, got {type(reference).__name__}"
        )


def check_duration(duration: Any) -> float | None:
    """``duration`` as a float > 0 s, or None."""
    return None if duration is None else check.positive("duration", duration, "s")
