"""The sweep specification (TOML): nominal stage, compensators, trajectories, spreads.

Layout (``docs/sweeps.md`` documents every key; ``examples/09_sweep.toml`` is one)::

    runs = 200                  # random draws (per grid point when there are grids)
    seed = 1
    compensators = ["pid", "kalman"]
    stage = "stage.toml"        # optional: the nominal stage (default Stage.default())
    # or: preset = "paper-calibrated"  (a named stage with its PID design, not both)
    plant = "plant.toml"        # optional: the plants' base (default: the nominal stage)
    # or a [plant] table of changes to the nominal stage, e.g. an unmodelled mode:
    # [plant.mode]
    # frequency = 400.0
    # damping = 0.02
    # mass_ratio = 0.2
    [trajectory]                # or [[trajectories]] for several
    kind = "sine"
    amplitude_nm = 2000
    frequency_hz = 0.5
    duration_s = 2
    [uncertain.mass]
    distribution = "uniform"
    low = 8.0
    high = 12.0

Every key is checked; an unknown key or a bad value raises ``ValueError`` naming the key,
the value and what is allowed. Plants are numbered ``0 .. plants - 1``
(:attr:`SweepSpec.plants` = ``runs`` x the product of the grid sizes); plant ``p`` sits
at grid point ``p // runs`` and its random draws come from
``SeedSequence(seed, spawn_key=(p, ...))`` (see :mod:`.sampling`), so a plant is the same
whatever the workers, their order or the batching.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ... import _validate as check
from ..._version import __version__
from ...compensators import ConstantR, ObserverConfig, VelocityScaledR
from ...io.tomlfile import read_toml
from ...stage import Stage
from ..controllers import DEFAULT_BANDWIDTH_HZ, Controller, compensator_kinds
from . import distributions, parameters
from .distributions import Distribution

#: the command line's --observer names, and what each is among the studies' controllers;
#: a name of :class:`~nanostage.studies.controllers.Controller` is accepted as it is
ALIASES = {
    "none": Controller.PID,
    "kalman": Controller.PID_KF,
    "kalman-adaptive": Controller.PID_KF_ADAPTIVE,
}
TOP_KEYS = (
    "runs",
    "seed",
    "compensators",
    "trajectory",
    "trajectories",
    "uncertain",
    "stage",
    "preset",
    "plant",
    "observer_config",
    "bandwidth_hz",
    "batch_size",
    "worst_cases",
    "margins",
)
MAX_RUNS = 1_000_000
#: most closed-loop runs of one sweep (plants x compensators x trajectories)
MAX_TOTAL = 10_000_000
#: longest trajectory of a sweep run (s)
MAX_DURATION_S = 600.0
#: shortest amplitude or distance (nm), as the command line's
MIN_LENGTH_NM = 1e-3
#: runs per batch the default batch size aims at: about 0.1 to 1 s of work per task
BATCH_RUNS = 64
#: batches the default batch size aims at: enough for the progress bar and resuming
BATCH_COUNT = 64

_SINE_KEYS = {"kind", "name", "amplitude_nm", "frequency_hz", "duration_s"}
_LINEAR_KEYS = {
    "kind",
    "name",
    "distance_nm",
    "max_velocity_nm_s",
    "max_acceleration_nm_s2",
    "max_jerk_nm_s3",
    "dwell_s",
    "return_trip",
    "duration_s",
}


@dataclass(frozen=True)
class TrajectorySpec:
    """One reference trajectory of the sweep, as ``nanostage simulate`` builds it.

    Parameters
    ----------
    kind : str
        ``"sine"`` or ``"linear"``.
    name : str
        Label in ``runs.parquet``.
    values : tuple of (str, float or bool)
        The trajectory's keys in command-line units (nm, Hz, s), defaults filled in.
    """

    kind: str
    name: str
    values: tuple[tuple[str, Any], ...]

    def get(self, key: str) -> Any:
        """The value of ``key``.

        Parameters
        ----------
        key : str
            A key of the trajectory (``amplitude_nm``, ``distance_nm``, ...).

        Returns
        -------
        object
            Its value, defaults filled in.
        """
        return dict(self.values)[key]

    def build(self, rate: float):
        """The reference, the last control instant and the start of the metric window.

        As ``nanostage simulate``: a sine runs ``duration_s`` (two periods if omitted)
        and is evaluated from its second period on when it lasts two periods or more; a
        linear move is evaluated over its whole length.

        Parameters
        ----------
        rate : float
            The control rate (Hz).

        Returns
        -------
        reference : Trajectory
            Sampled at ``rate``.
        end : float
            Simulated time (s).
        start : float
            Start of the metric window (s).
        """
        from ...trajectory import move_duration, point_to_point, sine
        from ...trajectory._trajectory import grid_count

        v = dict(self.values)
        nm = 1e-9
        if self.kind == "sine":
            duration = v["duration_s"]
            n = round(duration * rate)
            ref = sine(v["amplitude_nm"] * nm, v["frequency_hz"], duration, rate)
            period = 1.0 / v["frequency_hz"]
            start = period if n / rate >= 2 * period else 0.0
            return ref, (n - 1) / rate, start
        move = (
            v["distance_nm"] * nm,
            v["max_velocity_nm_s"] * nm,
            v["max_acceleration_nm_s2"] * nm,
            v["max_jerk_nm_s3"] * nm,
        )
        rests = {
            "dwell": v["dwell_s"],
            "return_trip": v["return_trip"],
            "origin_dwell": v["dwell_s"],
        }
        duration = move_duration(*move, **rests)
        ref = point_to_point(*move, rate, **rests)
        end = (grid_count(duration, rate) - 1) / rate
        if v["duration_s"] is not None:
            end = max(end, v["duration_s"])
        return ref, end, 0.0


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, validated sweep.

    Parameters
    ----------
    runs : int
        Random draws per grid point (1 to 1e6).
    seed : int
        Root of every run's seed (0 to 2**32 - 1).
    compensators : tuple of str
        Names as given (``"pid"``, ``"kalman"``, ...).
    trajectories : tuple of TrajectorySpec
        The references.
    uncertain : tuple of (str, Distribution)
        Parameter name and spread, in the spec's order.
    stage : Stage
        The nominal stage: every controller is designed on it.
    bandwidth_hz : float
        PID crossover (Hz).
    pid_options : tuple of (str, float)
        Further arguments of :meth:`~nanostage.PID.for_stage` (``integral_ratio``,
        ``phase_margin_deg``, ``nonlinear_gain``, ``nonlinear_width``): a preset's, none
        without one.
    preset : str, optional
        The preset (:mod:`nanostage.presets`) the nominal stage and PID design come from.
    plant : Stage, optional
        The plants' base: the sampled parameters are set on it (:attr:`plant_base`). None
        (the default) is the nominal stage itself; a stage apart from it is a plant the
        controllers do not know (an unmodelled mode, a delay, other friction).
    observer : ObserverConfig
        Observer tuning with constant R.
    adaptive : ObserverConfig
        Observer tuning with velocity-scaled R.
    batch_size : int
        Plants per task (each runs every compensator and trajectory).
    worst_cases : int
        Worst runs per compensator whose traces the report shows.
    margins : bool
        Also analyse each plant's linear loop under each compensator (python-control,
        :func:`nanostage.analysis.analyze_loop`): stability, disk, gain and phase margins
        and the peak of ``|S|`` per run. About 0.5 s per plant and compensator.
    source : str
        Where the spec came from.
    """

    runs: int
    seed: int
    compensators: tuple[str, ...]
    trajectories: tuple[TrajectorySpec, ...]
    uncertain: tuple[tuple[str, Distribution], ...]
    stage: Stage
    bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ
    pid_options: tuple[tuple[str, float], ...] = ()
    preset: str | None = None
    plant: Stage | None = None
    observer: ObserverConfig = field(default_factory=ObserverConfig.paper)
    adaptive: ObserverConfig = field(default_factory=lambda: ObserverConfig.paper(True))
    batch_size: int = 1
    worst_cases: int = 3
    margins: bool = False
    source: str = "spec"

    @property
    def plant_base(self) -> Stage:
        """The stage the sampled parameters are set on: :attr:`plant`, else the nominal."""
        return self.stage if self.plant is None else self.plant

    @property
    def grid(self) -> tuple[tuple[str, Distribution], ...]:
        """The grid axes, in the spec's order."""
        return tuple((n, d) for n, d in self.uncertain if d.is_grid)

    @property
    def grid_points(self) -> int:
        """Product of the grid sizes (1 without grids)."""
        return math.prod(len(d.values) for _, d in self.grid)

    @property
    def plants(self) -> int:
        """Sampled plants: ``runs`` x :attr:`grid_points`."""
        return self.runs * self.grid_points

    @property
    def runs_per_plant(self) -> int:
        """Closed-loop runs per plant: compensators x trajectories."""
        return len(self.compensators) * len(self.trajectories)

    @property
    def total_runs(self) -> int:
        """Rows of ``runs.parquet``."""
        return self.plants * self.runs_per_plant

    @property
    def batches(self) -> int:
        """Tasks: ``ceil(plants / batch_size)``."""
        return -(-self.plants // self.batch_size)

    def controller(self, name: str) -> Controller:
        """The studies' controller label of a compensator name.

        Parameters
        ----------
        name : str
            A name of :attr:`compensators` (``"kalman"``, ``"pid+kf"``, ...).

        Returns
        -------
        Controller
            The label :func:`~nanostage.studies.controllers.build_controller` takes.
        """
        return _label(name)

    def canonical(self) -> dict[str, Any]:
        """Everything that decides the results, as plain JSON values (for the hash).

        Returns
        -------
        dict
            The spec with the nominal stage and observer tunings written out.
        """
        return {
            "nanostage_version": __version__,
            "runs": self.runs,
            "seed": self.seed,
            "compensators": list(self.compensators),
            "trajectories": [
                {"kind": t.kind, "name": t.name, **dict(t.values)} for t in self.trajectories
            ],
            "uncertain": {n: d.to_dict() for n, d in self.uncertain},
            "stage": self.stage.to_dict(),
            # only when given: the hash of a spec without a plant key is unchanged
            **({} if self.plant is None else {"plant": self.plant.to_dict()}),
            "bandwidth_hz": self.bandwidth_hz,
            "pid_options": dict(self.pid_options),
            "observer": self.observer.to_dict(),
            "adaptive": self.adaptive.to_dict(),
            "batch_size": self.batch_size,
            # only when asked: the hash of a spec without margins is unchanged
            **({"margins": True} if self.margins else {}),
        }

    def digest(self) -> str:
        """SHA-256 of :meth:`canonical`: a resumed sweep must have the same.

        Returns
        -------
        str
            Hex digest.
        """
        text = json.dumps(self.canonical(), sort_keys=True, default=str, allow_nan=True)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


def default_batch_size(plants: int, runs_per_plant: int) -> int:
    """Plants per task: about :data:`BATCH_COUNT` tasks, at most :data:`BATCH_RUNS`
    closed-loop runs each (so a task lasts well above the scheduler's ~ms per task and
    a resumed sweep loses little).

    Parameters
    ----------
    plants : int
        Plants of the sweep.
    runs_per_plant : int
        Compensators x trajectories.

    Returns
    -------
    int
        At least 1.
    """
    by_count = -(-plants // BATCH_COUNT)
    cap = max(1, BATCH_RUNS // runs_per_plant)
    return max(1, min(by_count, cap))


def _number(
    key: str, value: Any, low: float, high: float, unit: str = "", low_open: bool = False
) -> float:
    return check.in_range(key, value, low, high, unit, low_open=low_open)


def _trajectory(key: str, table: Any, index: int) -> TrajectorySpec:
    if not isinstance(table, dict):
        raise ValueError(f"{key} must be a table, got {table!r}")
    kind = table.get("kind", "sine")
    if kind not in ("sine", "linear"):
        raise ValueError(f"{key}.kind must be 'sine' or 'linear', got {kind!r}")
    allowed = _SINE_KEYS if kind == "sine" else _LINEAR_KEYS
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ValueError(
            f"{key}: unknown key(s) {', '.join(unknown)} for kind {kind!r} "
            f"(allowed: {', '.join(sorted(allowed))})"
        )
    v: dict[str, Any] = {}
    if kind == "sine":
        v["amplitude_nm"] = _number(
            f"{key}.amplitude_nm", table.get("amplitude_nm", 2000.0), MIN_LENGTH_NM, 1e8, "nm"
        )
        v["frequency_hz"] = _number(
            f"{key}.frequency_hz", table.get("frequency_hz", 0.5), 0, 100, "Hz", True
        )
        default = 2.0 / v["frequency_hz"]
        v["duration_s"] = _number(
            f"{key}.duration_s", table.get("duration_s", default), 0, MAX_DURATION_S, "s", True
        )
        label = f"sine {v['amplitude_nm']:g} nm {v['frequency_hz']:g} Hz"
    else:
        v["distance_nm"] = check.finite(f"{key}.distance_nm", table.get("distance_nm", 1e7), "nm")
        if not MIN_LENGTH_NM <= abs(v["distance_nm"]) <= 1e9:
            raise ValueError(
                f"{key}.distance_nm must be {MIN_LENGTH_NM:g} to 1e9 nm in magnitude, "
                f"got {v['distance_nm']!r}"
            )
        for name, default, high in (
            ("max_velocity_nm_s", 4e5, 1e9),
            ("max_acceleration_nm_s2", 2e6, 1e10),
            ("max_jerk_nm_s3", 3e5, 1e12),
        ):
            v[name] = _number(f"{key}.{name}", table.get(name, default), 1e-3, high, "nm")
        v["dwell_s"] = _number(f"{key}.dwell_s", table.get("dwell_s", 1.0), 0, 600, "s")
        ret = table.get("return_trip", True)
        if not isinstance(ret, bool):
            raise ValueError(f"{key}.return_trip must be true or false, got {ret!r}")
        v["return_trip"] = ret
        dur = table.get("duration_s")
        v["duration_s"] = (
            None if dur is None else _number(f"{key}.duration_s", dur, 0, MAX_DURATION_S, "s", True)
        )
        label = f"linear {v['distance_nm']:g} nm" + (" with return" if ret else "")
    name = table.get("name", label)
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"{key}.name must be a non-empty string, got {name!r}")
    spec = TrajectorySpec(kind, name, tuple(v.items()))
    if kind == "linear":
        from ...trajectory import move_duration

        move = [
            v[k] * 1e-9
            for k in (
                "distance_nm",
                "max_velocity_nm_s",
                "max_acceleration_nm_s2",
                "max_jerk_nm_s3",
            )
        ]
        length = move_duration(
            *move, dwell=v["dwell_s"], return_trip=v["return_trip"], origin_dwell=v["dwell_s"]
        )
        if length > MAX_DURATION_S:
            raise ValueError(
                f"{key}: the move lasts {length:.6g} s, above the limit of {MAX_DURATION_S:g} s"
            )
        if v["duration_s"] is not None and v["duration_s"] < length:
            raise ValueError(
                f"{key}.duration_s must be >= the move's duration ({length:.3f} s), "
                f"got {v['duration_s']:g}"
            )
    return spec


def _label(name: str) -> Controller | str:
    """The study label of a spec's compensator name: an alias, a label or a kind."""
    if name in ALIASES:
        return ALIASES[name]
    return Controller(name) if name in {c.value for c in Controller} else name


def _compensators(value: Any) -> tuple[str, ...]:
    allowed = list(dict.fromkeys([*ALIASES, *(c.value for c in Controller), *compensator_kinds()]))
    if not isinstance(value, list) or not value:
        raise ValueError(
            f"compensators must be a non-empty list of names ({', '.join(allowed)}), got {value!r}"
        )
    names: list[str] = []
    for i, name in enumerate(value):
        if not isinstance(name, str) or name not in allowed:
            raise ValueError(f"compensators[{i}] must be one of {', '.join(allowed)}, got {name!r}")
        if any(_label(n) == _label(name) for n in names):
            raise ValueError(f"compensators[{i}]: {name!r} repeats a compensator already listed")
        names.append(name)
    return tuple(names)


def _observer_configs(path: Path | None) -> tuple[ObserverConfig, ObserverConfig]:
    if path is None:
        return ObserverConfig.paper(), ObserverConfig.paper(adaptive=True)
    cfg = ObserverConfig.from_toml(path)
    law = cfg.r_schedule
    if not isinstance(law, VelocityScaledR):
        law = ObserverConfig.paper(adaptive=True).r_schedule
    return ObserverConfig(cfg.Q, cfg.R, ConstantR()), ObserverConfig(cfg.Q, cfg.R, law)


def _relative(base: Path | None, key: str, value: Any) -> Path:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{key} must be a file name (a string), got {value!r}")
    path = Path(value)
    if not path.is_absolute() and base is not None:
        path = base / path
    if not path.is_file():
        raise ValueError(f"{key}: {str(path)!r} is not a readable file")
    return path


def from_dict(data: dict[str, Any], source: str = "spec", base: Path | None = None) -> SweepSpec:
    """Build a :class:`SweepSpec` from the TOML tables, checking every key.

    Parameters
    ----------
    data : dict
        The parsed TOML.
    source : str
        Where it came from (the file), for error messages.
    base : pathlib.Path, optional
        Folder that relative file names (``stage``, ``observer_config``) start from.

    Returns
    -------
    SweepSpec
        The validated spec.

    Raises
    ------
    ValueError
        ``"SOURCE: KEY ..."`` naming the key, the value and what is allowed.
    """
    try:
        return _from_dict(data, source, base)
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None


def _from_dict(data: dict[str, Any], source: str, base: Path | None) -> SweepSpec:
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise ValueError(f"unknown key(s) {', '.join(unknown)} (allowed: {', '.join(TOP_KEYS)})")
    stage_value = data.get("stage")
    preset = data.get("preset")
    pid_design: dict[str, float] = {"bandwidth_hz": DEFAULT_BANDWIDTH_HZ}
    if preset is not None:
        from ... import presets

        if not isinstance(preset, str) or preset not in presets.names():
            raise ValueError(f"preset must be one of {', '.join(presets.names())}, got {preset!r}")
        if stage_value is not None:
            given = repr(stage_value) if isinstance(stage_value, str) else "a [stage] table"
            raise ValueError(
                f"stage and preset exclude each other (the preset {preset} is a stage), "
                f"got stage = {given}"
            )
        stage, pid_design = presets.load(preset)
    elif stage_value is None:
        stage = Stage.default()
    elif isinstance(stage_value, dict):
        stage = Stage.from_dict(stage_value, source="stage")
    else:
        stage = Stage.from_toml(_relative(base, "stage", stage_value))
    plant = _plant(data.get("plant"), stage, base)
    plant_base = stage if plant is None else plant
    oc = data.get("observer_config")
    observer, adaptive = _observer_configs(
        None if oc is None else _relative(base, "observer_config", oc)
    )
    runs = check.integer("runs", data.get("runs", 1), 1, MAX_RUNS)
    seed = check.integer("seed", data.get("seed", 0), 0, 2**32 - 1)
    if "compensators" not in data:
        raise ValueError('compensators is required (a list such as ["pid", "kalman"])')
    compensators = _compensators(data["compensators"])
    if "trajectory" in data and "trajectories" in data:
        raise ValueError("give [trajectory] or [[trajectories]], not both")
    if "trajectories" in data:
        tables = data["trajectories"]
        if not isinstance(tables, list) or not tables:
            raise ValueError(f"trajectories must be a non-empty array of tables, got {tables!r}")
        trajectories = tuple(_trajectory(f"trajectories[{i}]", t, i) for i, t in enumerate(tables))
    else:
        trajectories = (_trajectory("trajectory", data.get("trajectory", {}), 0),)
    names = [t.name for t in trajectories]
    if len(set(names)) != len(names):
        raise ValueError(f"trajectory names must differ (give each a name), got {names}")
    pid_options = dict(pid_design)
    bandwidth = check.in_range(
        "bandwidth_hz",
        data.get("bandwidth_hz", pid_options.pop("bandwidth_hz")),
        0,
        1e9,
        "Hz",
        low_open=True,
    )
    from ...control import PID

    # the range of the design asked for: a preset's phase margin and integral ratio
    rule = {k: pid_options[k] for k in ("phase_margin_deg", "integral_ratio") if k in pid_options}
    low, high = PID.min_bandwidth_hz(stage, **rule), PID.max_bandwidth_hz(stage, **rule)
    if not low <= bandwidth <= high:
        what = (
            "bandwidth_hz"
            if "bandwidth_hz" in data or preset is None
            else (f"bandwidth_hz (the preset {preset}'s)")
        )
        raise ValueError(
            f"{what} must be in [{low:.3g}, {high:.4g}] Hz for this stage "
            f"(PID.min_bandwidth_hz .. PID.max_bandwidth_hz), got {bandwidth:g}"
        )
    table = data.get("uncertain", {})
    if not isinstance(table, dict):
        raise ValueError(f"uncertain must be a table of parameters, got {table!r}")
    uncertain = []
    for name, entry in _flatten(table):
        key = f"uncertain.{name}"
        try:
            nominal = parameters.nominal_value(plant_base, name)
        except ValueError as exc:
            hint = (
                f" (the plants get a {name.split('.')[0]} the nominal stage lacks with a "
                f"[plant.{name.split('.')[0]}] table)"
                if "." in name and plant is None
                else ""
            )
            raise ValueError(f"{key}: {exc}{hint}") from None
        integer = isinstance(nominal, int) and name not in parameters.DERIVED
        dist = distributions.parse(key, entry, integer)
        _check_bounds(key, plant_base, name, dist)
        uncertain.append((name, dist))
    spec = SweepSpec(
        runs=runs,
        seed=seed,
        compensators=compensators,
        trajectories=trajectories,
        uncertain=tuple(uncertain),
        stage=stage,
        bandwidth_hz=bandwidth,
        pid_options=tuple(pid_options.items()),
        preset=preset,
        plant=plant,
        observer=observer,
        adaptive=adaptive,
        source=source,
    )
    if spec.total_runs > MAX_TOTAL:
        raise ValueError(
            f"the sweep has {spec.total_runs} runs (runs x grid points x compensators x "
            f"trajectories), above the limit of {MAX_TOTAL}"
        )
    default = default_batch_size(spec.plants, spec.runs_per_plant)
    batch = check.integer("batch_size", data.get("batch_size", default), 1, MAX_RUNS)
    worst = check.integer("worst_cases", data.get("worst_cases", 3), 0, 20)
    margins = data.get("margins", False)
    if not isinstance(margins, bool):
        raise ValueError(f"margins must be true or false, got {margins!r}")
    from dataclasses import replace

    return replace(spec, batch_size=batch, worst_cases=worst, margins=margins)


def _plant(value: Any, stage: Stage, base: Path | None) -> Stage | None:
    """The ``plant`` key: a stage TOML file, or a table of changes to the nominal stage
    (a nested table such as ``[plant.mode]`` or ``[plant.friction]`` changes the nominal's
    table key by key; one naming another friction ``model`` replaces it whole)."""
    if value is None:
        return None
    if isinstance(value, str):
        plant = Stage.from_toml(_relative(base, "plant", value))
    elif isinstance(value, dict) and value:
        merged = stage.to_dict()
        for key, change in value.items():
            own = merged.get(key)
            if (
                isinstance(change, dict)
                and isinstance(own, dict)
                and change.get("model", own.get("model")) == own.get("model")
            ):
                change = {**own, **change}
            merged[key] = change
        plant = Stage.from_dict(merged, source="plant")
    else:
        raise ValueError(
            f"plant must be a stage TOML file name or a table of stage fields, got {value!r}"
        )
    if plant.control_rate != stage.control_rate:
        raise ValueError(
            f"plant: control_rate must equal the nominal stage's {stage.control_rate:g} Hz "
            f"(the controllers' clock), got {plant.control_rate:g}"
        )
    return plant


def _flatten(table: dict, prefix: str = "") -> list[tuple[str, Any]]:
    """``[uncertain.friction.coulomb_force]`` parses as nested tables: back to dotted
    names (a table with a ``distribution`` key is a parameter)."""
    out = []
    for key, value in table.items():
        name = prefix + key
        if isinstance(value, dict) and "distribution" not in value and value:
            out.extend(_flatten(value, name + "."))
        else:
            out.append((name, value))
    return out


def _check_bounds(key: str, stage: Stage, name: str, dist: Distribution) -> None:
    """The bounds (or grid values) must make valid plants: refused here, naming the key,
    rather than in every run."""
    points = (
        list(dist.values)
        if dist.is_grid
        else [v for v in (dist.low, dist.high) if math.isfinite(v)]
    )
    if dist.kind == "lognormal" and dist.low == 0.0:  # not truncated below: never drawn
        points = points[1:]
    for value in points:
        v: float | int = int(value) if dist.integer else value
        try:
            parameters.apply(stage, {name: v})
        except ValueError as exc:
            what = "value" if dist.is_grid else "bound"
            raise ValueError(f"{key}: {what} {value:g} makes an invalid plant: {exc}") from None


def load(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec file.

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file.

    Returns
    -------
    SweepSpec
        The validated spec; relative file names in it start from the file's folder.
    """
    path = Path(path)
    return from_dict(read_toml(path), source=str(path), base=path.parent)
