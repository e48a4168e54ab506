"""C emitter of "no compensator": no feedforward (the loop's ``NONE`` kernel code)."""

from __future__ import annotations

from ._base import CompensatorC
from ._precision import Precision


def emit_none(compensator: None, precision: Precision) -> CompensatorC:
    """PID alone: ``u_ff = 0`` and no estimate, as the loop's ``NONE`` kernel.

    Parameters
    ----------
    compensator : None
        No compensator.
    precision : Precision
        The arithmetic type.

    Returns
    -------
    CompensatorC
        The pieces (no types, no state).
    """
    zero = precision.literal(0.0)
    return CompensatorC(
        title="no compensator (PID alone)",
        types="",
        param_member="",
        state_member="",
        functions="",
        init="",
        step=(
            f"    u_ff = {zero};\n    c->f_hat = {zero};\n    c->innovation = {zero};\n"
            f"    c->nis = {zero};\n"
        ),
    )
