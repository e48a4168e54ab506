"""Boundary checks shared by every parameter dataclass and public function.

Each check raises ``ValueError`` whose message names the field, quotes the bad value
and states the allowed range, e.g. ``coulomb_force must be > 0 N, got -1.0``.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np


def _fmt_unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def finite(name: str, value: Any, unit: str = "") -> float:
    """Return ``value`` as a float, refusing NaN, infinities and non-numbers.

    A number is a real Python or NumPy scalar: a string (``"0.2"``), a bool, an array or a
    list is refused, however it would convert.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a finite number{_fmt_unit(unit)}, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a finite number{_fmt_unit(unit)}, got {value!r}"
        ) from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be a finite number{_fmt_unit(unit)}, got {value!r}")
    return x


def positive(name: str, value: Any, unit: str = "") -> float:
    """Return ``value`` as a float after checking it is finite and ``> 0``."""
    x = finite(name, value, unit)
    if x <= 0.0:
        raise ValueError(f"{name} must be > 0{_fmt_unit(unit)}, got {value!r}")
    return x


def nonnegative(name: str, value: Any, unit: str = "") -> float:
    """Return ``value`` as a float after checking it is finite and ``>= 0``."""
    x = finite(name, value, unit)
    if x < 0.0:
        raise ValueError(f"{name} must be >= 0{_fmt_unit(unit)}, got {value!r}")
    return x


def in_range(
    name: str,
    value: Any,
    low: float,
    high: float,
    unit: str = "",
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Return ``value`` as a float after checking ``low <= value <= high``.

    ``low_open``/``high_open`` make the bound strict. The message shows the interval
    in mathematical notation, e.g. ``(0, 1]``.
    """
    x = finite(name, value, unit)
    too_low = x <= low if low_open else x < low
    too_high = x >= high if high_open else x > high
    if too_low or too_high:
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        raise ValueError(
            f"{name} must be in {left}{low:g}, {high:g}{right}{_fmt_unit(unit)}, got {value!r}"
        )
    return x


def integer(name: str, value: Any, low: int, high: int | None = None) -> int:
    """Return ``value`` as an int after checking it is integral and in ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        if not (isinstance(value, float) and value.is_integer()):
            raise ValueError(f"{name} must be an integer, got {value!r}")
    n = int(value)
    if n < low or (high is not None and n > high):
        upper = "inf)" if high is None else f"{high}]"
        raise ValueError(f"{name} must be an integer in [{low}, {upper}, got {value!r}")
    return n


def array_1d(name: str, value: Any, *, min_length: int = 1) -> np.ndarray:
    """Return ``value`` as a contiguous float64 1-D array of finite values.

    Refuses empty arrays (fewer than ``min_length`` samples), arrays of another
    dimension and arrays holding NaN or infinities (the first bad index is named).
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 1-D array of numbers, got {value!r}") from None
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got an array of shape {arr.shape}")
    if arr.size < min_length:
        raise ValueError(f"{name} must hold at least {min_length} sample(s), got {arr.size}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise ValueError(
            f"{name} must hold only finite values, got {float(arr[bad[0]])} at index {bad[0]}"
        )
    return np.ascontiguousarray(arr)
