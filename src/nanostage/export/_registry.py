"""One C emitter per compensator kind: adding a compensator to the export is one file
and one line here."""

from __future__ import annotations

from collections.abc import Callable

from ._base import CompensatorC
from ._feedforward import emit_feedforward
from ._kalman import emit_kalman
from ._linear import emit_linear
from ._none import emit_none
from ._precision import Precision

#: ``Compensator.kind`` (``"none"`` for no compensator) -> its C emitter
EMITTERS: dict[str, Callable[..., CompensatorC]] = {
    "none": emit_none,
    # every Kalman kind is the one filter with its R law (the law is in the packed array)
    "kalman": emit_kalman,
    "kalman-adaptive": emit_kalman,
    "kalman-reference": emit_kalman,
    "kalman-mehra": emit_kalman,
    "kalman-sage-husa": emit_kalman,
    "dob": emit_linear,
    "eso": emit_linear,
    # LuGre and GMS nominal friction only (the emitter refuses the other models)
    "feedforward": emit_feedforward,
    "feedforward+kalman": emit_feedforward,
}


def supported_compensators() -> tuple[str, ...]:
    """The compensator kinds the C export can write.

    Returns
    -------
    tuple of str
        Kinds as in the compensator registry, ``"none"`` first.
    """
    return tuple(EMITTERS)


def emit_compensator(compensator, precision: Precision) -> CompensatorC:
    """The C pieces of ``compensator`` (None: no compensator).

    Parameters
    ----------
    compensator : Compensator or None
        The compensator built on the nominal stage.
    precision : Precision
        The arithmetic type.

    Returns
    -------
    CompensatorC
        Its pieces.

    Raises
    ------
    ValueError
        If its kind has no emitter (the message names it and the supported kinds).
    """
    kind = "none" if compensator is None else getattr(compensator, "kind", None)
    if kind not in EMITTERS:
        raise ValueError(
            f"compensator {kind!r} ({type(compensator).__name__}) has no C export; "
            f"supported: {', '.join(EMITTERS)}"
        )
    return EMITTERS[kind](compensator, precision)
