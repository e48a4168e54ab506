"""Friction models by name: to and from plain dictionaries (TOML tables)."""

from __future__ import annotations

import dataclasses
from typing import Any

from ._base import FrictionModel


def to_dict(model: FrictionModel) -> dict[str, Any]:
    """A friction model as a plain dictionary: ``{"model": name, field: value, ...}``.

    Parameters
    ----------
    model : FrictionModel
        Any model of :mod:`nanostage.friction`.

    Returns
    -------
    dict
        The model name under ``"model"`` and every init field (tuples as lists).
    """
    out: dict[str, Any] = {"model": type(model).__name__}
    for f in dataclasses.fields(model):
        if not f.init:
            continue
        value = getattr(model, f.name)
        if value is None:
            continue
        out[f.name] = list(value) if isinstance(value, tuple | list) else value
    return out


def from_dict(data: dict[str, Any], where: str = "friction") -> FrictionModel:
    """Build a friction model from :func:`to_dict`'s form, refusing unknown keys.

    Parameters
    ----------
    data : dict
        ``{"model": name, field: value, ...}``.
    where : str
        Name of the table, for error messages.

    Returns
    -------
    FrictionModel
        The validated model.

    Raises
    ------
    ValueError
        Unknown model name, unknown or missing keys, or invalid values (the model's own
        validation names the field).
    """
    if not isinstance(data, dict):
        raise ValueError(f"[{where}] must be a table, got {type(data).__name__}")
    data = dict(data)
    name = data.pop("model", None)
    models = FrictionModel.registered()
    if not isinstance(name, str) or name not in models:
        raise ValueError(f"[{where}] model must be one of {', '.join(models)}, got {name!r}")
    cls = models[name]
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ValueError(
            f"[{where}] unknown key(s) {', '.join(unknown)} for {name} "
            f"(allowed: {', '.join(fields)})"
        )
    missing = [
        n
        for n, f in fields.items()
        if n not in data
        and f.default is dataclasses.MISSING
        and f.default_factory is dataclasses.MISSING
    ]
    if missing:
        raise ValueError(f"[{where}] missing key(s) {', '.join(missing)} for {name}")
    kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    try:
        return cls(**kwargs)
    except TypeError as exc:  # a value of the wrong type the checks did not catch
        raise ValueError(f"[{where}] {exc}") from None
