"""Addressing the plant's parameters by name: ``mass``, ``friction.coulomb_force``, ...

A parameter is a dotted path into the nominal :class:`~nanostage.stage.Stage`: each part
but the last names a field holding a frozen dataclass (``friction`` holds the friction
model), the last a number field of it. Setting a value rebuilds the path's dataclasses
with :func:`dataclasses.replace`, so every value is validated by the class that owns it
(a negative mass is refused by ``Stage`` itself). Any number field of the stage or of
anything it holds is addressable this way, with no list to maintain: a ``mode`` field of
the stage holding a dataclass with a ``frequency`` makes ``mode.frequency`` a parameter.

Parameters that are not one field are :data:`DERIVED`: a name and a function
``(stage, value) -> stage``, one line each. ``friction.scale`` multiplies every field of
the friction model that is proportional to a force (:data:`FORCE_FIELDS`), so the friction
force at any displacement and velocity scales by the factor (for GMS: ``k_i z_i`` and
``alpha_i s(v)`` both scale, and the attraction ``C`` in ``dF_i/dt`` with them; for LuGre,
``sigma0``, ``sigma1``, ``Fc``, ``Fs`` and ``sigma2`` scale and the bristle deflection
``z`` does not).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable
from typing import Any

from ...stage import Stage

#: fields of the friction models that are proportional to a force (N, N/m, N s/m, N/s);
#: ``friction.scale`` multiplies them all
FORCE_FIELDS = frozenset(
    {
        "coulomb_force",
        "static_force",
        "viscous_coefficient",
        "stiffness",
        "stiffnesses",
        "damping",
        "attraction",
        "bristle_stiffness",
        "bristle_damping",
    }
)


def _scale_friction(stage: Stage, factor: float) -> Stage:
    if not (isinstance(factor, numbers.Real) and math.isfinite(factor) and factor > 0):
        raise ValueError(f"friction.scale must be a finite number > 0, got {factor!r}")
    model = stage.friction
    changes: dict[str, Any] = {}
    for f in dataclasses.fields(model):
        value = getattr(model, f.name)
        if f.name not in FORCE_FIELDS or value is None:
            continue
        if isinstance(value, tuple):
            changes[f.name] = tuple(factor * v for v in value)
        else:
            changes[f.name] = factor * value
    return stage.replace(friction=dataclasses.replace(model, **changes))


#: parameters that are not one field: name -> (function, what it is)
DERIVED: dict[str, tuple[Callable[[Stage, float], Stage], str]] = {
    "friction.scale": (_scale_friction, "factor on every force-proportional friction field"),
}


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _number_fields(obj: Any) -> list[str]:
    return [f.name for f in dataclasses.fields(obj) if _is_number(getattr(obj, f.name))]


def _nested_fields(obj: Any) -> list[str]:
    return [
        f.name for f in dataclasses.fields(obj) if dataclasses.is_dataclass(getattr(obj, f.name))
    ]


def addressable(stage: Stage) -> list[str]:
    """Every parameter name of ``stage``: its number fields, those of the dataclasses it
    holds (dotted), and :data:`DERIVED` ones that apply to it.

    Parameters
    ----------
    stage : Stage
        The nominal stage.

    Returns
    -------
    list of str
        Sorted names.
    """
    names: list[str] = []

    def walk(obj: Any, prefix: str) -> None:
        names.extend(prefix + n for n in _number_fields(obj))
        for n in _nested_fields(obj):
            walk(getattr(obj, n), f"{prefix}{n}.")

    walk(stage, "")
    names.extend(
        n for n in DERIVED if n.split(".")[0] in {f.name for f in dataclasses.fields(stage)}
    )
    return sorted(names)


def nominal_value(stage: Stage, path: str) -> float | int:
    """The value of ``path`` on ``stage`` (1.0 for a :data:`DERIVED` factor).

    Parameters
    ----------
    stage : Stage
        The nominal stage.
    path : str
        A parameter name.

    Returns
    -------
    float or int
        The value.

    Raises
    ------
    ValueError
        An unknown name: the message lists the names the stage has.
    """
    if path in DERIVED:
        return 1.0
    obj: Any = stage
    parts = path.split(".")
    for i, part in enumerate(parts):
        if not dataclasses.is_dataclass(obj) or part not in {
            f.name for f in dataclasses.fields(obj)
        }:
            where = ".".join(parts[:i]) or "the stage"
            holder = type(obj).__name__ if obj is not None else "nothing"
            raise ValueError(
                f"unknown parameter {path!r}: {where} ({holder}) has no field {part!r}; "
                f"parameters of this stage: {', '.join(addressable(stage))}"
            )
        obj = getattr(obj, part)
    if not _is_number(obj):
        raise ValueError(
            f"parameter {path!r} is not a number field (it holds {type(obj).__name__}); "
            f"parameters of this stage: {', '.join(addressable(stage))}"
        )
    return obj


def is_integer(stage: Stage, path: str) -> bool:
    """Whether ``path`` holds an integer (``measurement_delay``, ``dac_bits``, ...).

    Parameters
    ----------
    stage : Stage
        The nominal stage.
    path : str
        A parameter name.

    Returns
    -------
    bool
        True for an int field.
    """
    return isinstance(nominal_value(stage, path), numbers.Integral)


def _set(obj: Any, parts: list[str], value: Any) -> Any:
    head = parts[0]
    if len(parts) == 1:
        new = value
    else:
        new = _set(getattr(obj, head), parts[1:], value)
    if isinstance(obj, Stage):
        return obj.replace(**{head: new})
    return dataclasses.replace(obj, **{head: new})


def apply(stage: Stage, values: dict[str, float | int]) -> Stage:
    """``stage`` with the parameters ``values`` set, in the order given.

    Parameters
    ----------
    stage : Stage
        The nominal stage.
    values : dict
        Parameter name to value (SI units; a factor for ``friction.scale``).

    Returns
    -------
    Stage
        The plant, validated by the classes that own the fields.

    Raises
    ------
    ValueError
        An unknown name, or a value the owning class refuses (its message names the field).

    Examples
    --------
    >>> from nanostage import Stage
    >>> plant = apply(Stage.default(), {"mass": 12.0, "friction.coulomb_force": 0.22})
    >>> plant.mass, plant.friction.coulomb_force
    (12.0, 0.22)
    """
    for path, value in values.items():
        if path in DERIVED:
            stage = DERIVED[path][0](stage, value)
            continue
        nominal_value(stage, path)
        stage = _set(stage, path.split("."), value)
    return stage
