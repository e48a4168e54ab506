"""The C arithmetic type of an export and its exact literals."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the precisions an export can be written in
PRECISIONS = ("float64", "float32")


@dataclass(frozen=True)
class Precision:
    """``ns_real``: ``double`` (float64) or ``float`` (float32), and how to write its numbers.

    Parameters
    ----------
    name : str
        ``"float64"`` or ``"float32"``.
    """

    name: str

    def __post_init__(self) -> None:
        if self.name not in PRECISIONS:
            raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, got {self.name!r}")

    @property
    def ctype(self) -> str:
        """The C type of ``ns_real``."""
        return "double" if self.name == "float64" else "float"

    @property
    def suffix(self) -> str:
        """The suffix of the ``<math.h>`` functions (``floorf`` in float32)."""
        return "" if self.name == "float64" else "f"

    def literal(self, value: float) -> str:
        """``value`` as a C literal of ``ns_real`` that reads back to the same number.

        float64: ``%.17g`` (17 significant digits round-trip every double); float32: the
        value rounded once to float32 (``numpy.float32``, round to nearest, as a C cast
        does) written with ``%.9g`` and the ``f`` suffix. ``inf`` is ``INFINITY``.

        Parameters
        ----------
        value : float
            A finite number or ``+-inf``.

        Returns
        -------
        str
            The literal.
        """
        value = float(value)
        if math.isnan(value):
            raise ValueError("a parameter of the export is NaN")
        if math.isinf(value):
            return "INFINITY" if value > 0 else "(-INFINITY)"
        if self.name == "float64":
            text = f"{value:.17g}"
        else:
            f32 = np.float32(value)
            if not np.isfinite(f32):
                raise ValueError(
                    f"parameter {value!r} overflows float32 (|x| <= 3.4e38): export in float64"
                )
            text = f"{float(f32):.9g}"
        if not any(ch in text for ch in ".en"):
            text += ".0"
        if self.name == "float32":
            text += "f"
        return f"({text})" if text.startswith("-") else text

    def array(self, values) -> str:
        """A brace-enclosed C initialiser of ``values`` (one literal per element)."""
        return "{" + ", ".join(self.literal(v) for v in np.ravel(values)) + "}"
