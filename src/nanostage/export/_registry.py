"""One C emitter per compensator kind: adding a compensator to the export is one file
and one line here."""

from __future__ import annotations

from collections.abc import Callable

from ._base import CompensatorC
from ._kalman import emit_kalman
from ._none import emit_none
from ._precision import Precision

#: ``Compensator.kind`` (``"none"`` for no compensator) -> its C emitter
EMITTERS: dict[str, Callable[..., CompensatorC]] = {
    "none": emit_none,
    "kalman": emit_kalman,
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
