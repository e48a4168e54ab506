"""The spread of one uncertain parameter: a distribution within bounds, or a grid.

Every random draw is one uniform number ``u`` in [0, 1) put through the inverse CDF of
the distribution, truncated to its bounds where it has them:
``x = F^-1(F(low) + u (F(high) - F(low)))``, so a truncated draw is exact (no rejection
loop whose length depends on the seed) and costs the same for every distribution.

===============  =====================================  ===================================
distribution     keys                                   draw
===============  =====================================  ===================================
``uniform``      ``low``, ``high``                      ``low + u (high - low)``
``normal``       ``mean``, ``std`` [, ``low``, ``high``]  Gaussian, truncated to the bounds
``lognormal``    ``median``, ``sigma`` [, bounds]       ``median exp(sigma z)``, z Gaussian
``grid``         ``values`` or ``low, high, count``     every value (a grid axis)
===============  =====================================  ===================================

An integer parameter (``measurement_delay``) takes ``uniform`` (every integer in
``[low, high]`` equally likely) or ``grid``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ... import _validate as check

KINDS = ("uniform", "normal", "lognormal", "grid")
#: most points of one grid axis
MAX_GRID = 10_000
_KEYS = {
    "uniform": {"distribution", "low", "high"},
    "normal": {"distribution", "mean", "std", "low", "high"},
    "lognormal": {"distribution", "median", "sigma", "low", "high"},
    "grid": {"distribution", "values", "low", "high", "count"},
}


def _std_normal_cdf(x: float) -> float:
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


@dataclass(frozen=True)
class Distribution:
    """The spread of one parameter.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    low, high : float
        Bounds (``-inf``/``inf`` when a normal or log-normal one is not truncated).
    center : float
        ``mean`` (normal) or ``median`` (log-normal); unused otherwise.
    spread : float
        ``std`` (normal) or ``sigma`` of ``log x`` (log-normal); unused otherwise.
    values : tuple of float
        The grid's points (grid only).
    integer : bool
        The parameter holds an integer: uniform draws integers, grid values must be.
    """

    kind: str
    low: float = -math.inf
    high: float = math.inf
    center: float = 0.0
    spread: float = 0.0
    values: tuple[float, ...] = ()
    integer: bool = False

    @property
    def is_grid(self) -> bool:
        """True for a grid axis (no random draw)."""
        return self.kind == "grid"

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The values at the uniform numbers ``u`` in [0, 1) (inverse CDF, truncated).

        Parameters
        ----------
        u : numpy.ndarray
            Uniform draws.

        Returns
        -------
        numpy.ndarray
            Draws of this distribution (float; integers for an integer parameter).
        """
        from scipy.special import ndtri

        u = np.asarray(u, dtype=float)
        if self.kind == "uniform":
            if self.integer:
                lo, hi = int(self.low), int(self.high)
                return np.minimum(lo + np.floor(u * (hi - lo + 1)), hi)
            return self.low + u * (self.high - self.low)
        if self.kind == "grid":
            raise ValueError("a grid has no random draw")
        if self.kind == "normal":
            a = (self.low - self.center) / self.spread
            b = (self.high - self.center) / self.spread
        else:
            a = (
                (math.log(self.low) - math.log(self.center)) / self.spread
                if self.low > 0
                else -math.inf
            )
            b = (math.log(self.high) - math.log(self.center)) / self.spread
        fa, fb = _std_normal_cdf(a), _std_normal_cdf(b)
        z = ndtri(fa + u * (fb - fa))
        # rounding at the far tails: keep every draw within the bounds it was truncated to
        z = np.clip(z, a, b)
        if self.kind == "normal":
            return np.clip(self.center + self.spread * z, self.low, self.high)
        return np.clip(self.center * np.exp(self.spread * z), self.low, self.high)

    def describe(self) -> str:
        """A short text, e.g. ``normal(mean 10, std 0.5)``.

        Returns
        -------
        str
            The distribution and its parameters.
        """
        bounds = ""
        if self.kind in ("normal", "lognormal") and (
            math.isfinite(self.low) or math.isfinite(self.high)
        ):
            bounds = f", truncated to [{self.low:g}, {self.high:g}]"
        if self.kind == "uniform":
            return f"uniform[{self.low:g}, {self.high:g}]" + (" (integers)" if self.integer else "")
        if self.kind == "normal":
            return f"normal(mean {self.center:g}, std {self.spread:g}{bounds})"
        if self.kind == "lognormal":
            return f"lognormal(median {self.center:g}, sigma {self.spread:g}{bounds})"
        shown = ", ".join(f"{v:g}" for v in self.values[:6])
        return f"grid({len(self.values)} values: {shown}{', ...' if len(self.values) > 6 else ''})"

    def to_dict(self) -> dict[str, Any]:
        """The distribution in canonical form (for the spec's hash and ``summary.json``).

        Returns
        -------
        dict
            JSON-ready; infinite bounds as None.
        """

        def num(x: float) -> float | None:
            return x if math.isfinite(x) else None

        return {
            "distribution": self.kind,
            "low": num(self.low),
            "high": num(self.high),
            "center": self.center,
            "spread": self.spread,
            "values": list(self.values),
            "integer": self.integer,
        }


def parse(key: str, table: Any, integer: bool = False) -> Distribution:
    """Read ``[uncertain.NAME]``: a distribution or a grid, refusing unknown keys.

    Parameters
    ----------
    key : str
        The table's name in the spec (``uncertain.mass``), for error messages.
    table : dict
        Its keys (see the module docstring).
    integer : bool
        The parameter holds an integer.

    Returns
    -------
    Distribution
        The validated distribution.

    Raises
    ------
    ValueError
        Naming ``key`` and the bad entry, its value and the allowed range.
    """
    if not isinstance(table, dict):
        raise ValueError(f"{key} must be a table with a distribution key, got {table!r}")
    kind = table.get("distribution")
    if kind not in KINDS:
        raise ValueError(f"{key}.distribution must be one of {', '.join(KINDS)}, got {kind!r}")
    unknown = sorted(set(table) - _KEYS[kind])
    if unknown:
        raise ValueError(
            f"{key}: unknown key(s) {', '.join(unknown)} for distribution {kind!r} "
            f"(allowed: {', '.join(sorted(_KEYS[kind]))})"
        )

    def need(name: str) -> float:
        if name not in table:
            raise ValueError(f"{key}.{name} is required for distribution {kind!r}")
        return check.finite(f"{key}.{name}", table[name])

    def bounds(default_low: float) -> tuple[float, float]:
        low = check.finite(f"{key}.low", table["low"]) if "low" in table else default_low
        high = check.finite(f"{key}.high", table["high"]) if "high" in table else math.inf
        if not low < high:
            raise ValueError(f"{key}.high must be > {key}.low ({low:g}), got {high:g}")
        return low, high

    if kind == "uniform":
        low, high = need("low"), need("high")
        if integer:
            for name, _v in (("low", low), ("high", high)):
                check.integer(f"{key}.{name}", table[name], -(2**31), 2**31)
            if high < low:
                raise ValueError(f"{key}.high must be >= {key}.low ({low:g}), got {high:g}")
        elif not low < high:
            raise ValueError(f"{key}.high must be > {key}.low ({low:g}), got {high:g}")
        return Distribution("uniform", low, high, integer=integer)
    if kind == "grid":
        return _grid(key, table, integer)
    if integer:
        raise ValueError(
            f"{key}: an integer parameter takes distribution 'uniform' or 'grid', got {kind!r}"
        )
    if kind == "normal":
        mean, std = need("mean"), need("std")
        if std <= 0:
            raise ValueError(f"{key}.std must be > 0, got {table['std']!r}")
        low, high = bounds(-math.inf)
        if not low <= mean <= high:
            raise ValueError(
                f"{key}.mean must be within [low, high] = [{low:g}, {high:g}], got {mean:g}"
            )
        return Distribution("normal", low, high, mean, std)
    median, sigma = need("median"), need("sigma")
    if median <= 0:
        raise ValueError(f"{key}.median must be > 0, got {table['median']!r}")
    if sigma <= 0:
        raise ValueError(f"{key}.sigma must be > 0 (std of log x), got {table['sigma']!r}")
    low, high = bounds(0.0)
    if low < 0:
        raise ValueError(f"{key}.low must be >= 0 for a log-normal distribution, got {low:g}")
    if not low <= median <= high:
        raise ValueError(
            f"{key}.median must be within [low, high] = [{low:g}, {high:g}], got {median:g}"
        )
    return Distribution("lognormal", low, high, median, sigma)


def _grid(key: str, table: dict, integer: bool) -> Distribution:
    if "values" in table:
        if any(k in table for k in ("low", "high", "count")):
            raise ValueError(f"{key}: give either values or low, high and count, not both")
        raw = table["values"]
        if not isinstance(raw, list) or not raw or len(raw) > MAX_GRID:
            raise ValueError(f"{key}.values must be a list of 1 to {MAX_GRID} numbers, got {raw!r}")
        values = tuple(check.finite(f"{key}.values[{i}]", v) for i, v in enumerate(raw))
    else:
        missing = [k for k in ("low", "high", "count") if k not in table]
        if missing:
            raise ValueError(
                f"{key}: a grid needs values, or low, high and count (missing {', '.join(missing)})"
            )
        low = check.finite(f"{key}.low", table["low"])
        high = check.finite(f"{key}.high", table["high"])
        count = check.integer(f"{key}.count", table["count"], 1, MAX_GRID)
        if high < low:
            raise ValueError(f"{key}.high must be >= {key}.low ({low:g}), got {high:g}")
        values = tuple(float(v) for v in np.linspace(low, high, count))
    if len(set(values)) != len(values):
        raise ValueError(f"{key}: grid values must be distinct, got {list(values)}")
    if integer:
        for i, v in enumerate(values):
            if not float(v).is_integer():
                raise ValueError(
                    f"{key}.values[{i}] must be an integer (the parameter counts), got {v!r}"
                )
    return Distribution("grid", min(values), max(values), values=values, integer=integer)
