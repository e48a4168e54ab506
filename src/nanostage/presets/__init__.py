"""Named stages with their PID design: ``load("paper-calibrated")``.

A preset is a TOML file in this package: a ``[stage]`` table in the form of
:meth:`~nanostage.Stage.to_dict` and a ``[pid]`` table with the arguments of
:meth:`~nanostage.PID.for_stage` (``bandwidth_hz``, ``integral_ratio``,
``phase_margin_deg``, ``nonlinear_gain``, ``nonlinear_width``), and optionally a
``[calibration]`` table recording how it was found (read by :func:`record`, not by
:func:`load`). Each file names in a comment the command that produced it.

``default`` is :meth:`Stage.default` with the study's 80 Hz PID; ``paper-calibrated`` is
the stage and PID fitted to the founding paper's PID-only results
(``python examples/10_calibrate_paper.py --write``; docs/calibration.md).
"""

from __future__ import annotations

from importlib import resources
from typing import TYPE_CHECKING, Any

from ..io.tomlfile import read_toml

# Stage (and with it the friction kernels, numba) loads in load(): the command line lists
# names() when it builds its parsers
if TYPE_CHECKING:  # pragma: no cover
    from ..stage import Stage

#: the PID design of the default preset (the study's, docs/calibration.md)
DEFAULT_PID: dict[str, float] = {
    "bandwidth_hz": 80.0,
    "integral_ratio": 6.0,
    "phase_margin_deg": 45.0,
    "nonlinear_gain": 0.0,
    "nonlinear_width": 1e-6,
}
_PID_KEYS = frozenset(DEFAULT_PID)


def names() -> tuple[str, ...]:
    """The presets there are.

    Returns
    -------
    tuple of str
        ``"default"`` and the names of the package's TOML files, sorted.
    """
    files = resources.files(__name__)
    found = sorted(p.name[: -len(".toml")] for p in files.iterdir() if p.name.endswith(".toml"))
    return ("default", *found)


def load(name: str) -> tuple[Stage, dict[str, float]]:
    """A preset's stage and PID design.

    Parameters
    ----------
    name : str
        One of :func:`names`.

    Returns
    -------
    stage : Stage
        The stage (use it as nominal stage and plant).
    pid : dict
        Arguments of :meth:`~nanostage.PID.for_stage`: ``bandwidth_hz`` and the options
        ``integral_ratio``, ``phase_margin_deg``, ``nonlinear_gain``,
        ``nonlinear_width``. ``PID.for_stage(stage, **pid)`` builds the PID.

    Raises
    ------
    ValueError
        An unknown name (the message lists the known ones) or a malformed file.

    Examples
    --------
    >>> from nanostage import PID, presets
    >>> stage, pid = presets.load("default")
    >>> PID.for_stage(stage, **pid).kp > 0
    True
    """
    from ..stage import Stage

    known = names()
    if name not in known:
        raise ValueError(f"preset must be one of {', '.join(known)}, got {name!r}")
    if name == "default":
        return Stage.default(), dict(DEFAULT_PID)
    path = resources.files(__name__) / f"{name}.toml"
    with resources.as_file(path) as real:
        data = read_toml(real)
        source = f"preset {name} ({real.name})"
    unknown = sorted(set(data) - {"stage", "pid", "calibration"})
    if unknown or "stage" not in data:
        raise ValueError(f"{source}: expected tables [stage] and [pid], got {sorted(data)}")
    pid = data.get("pid", {})
    bad = sorted(set(pid) - _PID_KEYS)
    if bad:
        raise ValueError(f"{source}: unknown [pid] key(s) {', '.join(bad)}")
    return Stage.from_dict(data["stage"], source), {**DEFAULT_PID, **pid}


def record(name: str) -> dict[str, Any]:
    """A preset's ``[calibration]`` table: the fitted values, objective and its terms.

    Parameters
    ----------
    name : str
        A preset file's name (not ``"default"``).

    Returns
    -------
    dict
        The table (empty if the file has none).
    """
    if name not in names() or name == "default":
        raise ValueError(f"preset must be one of {', '.join(names()[1:])}, got {name!r}")
    with resources.as_file(resources.files(__name__) / f"{name}.toml") as real:
        return dict(read_toml(real).get("calibration", {}))


def to_toml(
    stage: Stage, pid: dict[str, float], command: str, calibration: dict | None = None
) -> str:
    """A preset file's text.

    Parameters
    ----------
    stage : Stage
        The stage.
    pid : dict
        Its PID design (keys of :data:`DEFAULT_PID`).
    command : str
        The command that produced it (written as the first comment).
    calibration : dict, optional
        How it was found, stored as ``[calibration]`` (see :func:`record`).

    Returns
    -------
    str
        TOML text :func:`load` reads.
    """
    import tomli_w

    body: dict[str, Any] = {
        "stage": stage.to_dict(),
        "pid": {k: float(pid[k]) for k in DEFAULT_PID},
    }
    if calibration:
        body["calibration"] = calibration
    head = f"# produced by: {command}\n# do not edit by hand: rerun the command\n"
    return head + tomli_w.dumps(body)
