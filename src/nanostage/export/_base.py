"""What a compensator's C emitter hands the controller generator."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CompensatorC:
    """The C pieces of one compensator, spliced into the controller's two files.

    The generated step calls the compensator first: its statements (``step``) read
    ``c->u_prev`` (the command after the DAC applied over the period that just ended, A),
    ``y`` (the position sample, m), ``v_r`` and ``a_r`` (the reference velocity, m/s, and
    acceleration, m/s^2, at this control instant; 0 through ``ns_controller_step``), all
    ``ns_real``, and assign ``u_ff`` (the feedforward current ``F_hat / k_A``, A),
    ``c->f_hat`` (N), ``c->innovation`` (m) and ``c->nis`` (the normalised innovation
    squared, 0 without an innovation covariance): the loop kernel's ``OUT_*`` columns.

    Parameters
    ----------
    title : str
        One line for the header's comment (what is exported).
    types : str
        Typedefs of the compensator's parameter and state structs (header).
    param_member : str
        Member of ``ns_params`` holding its parameters ("" for none).
    state_member : str
        Member of ``ns_controller`` holding its state ("" for none).
    functions : str
        ``static`` functions of the source file.
    init : str
        Statements of ``ns_controller_init_at(ns_controller *c, double x0)`` that set the
        parameters and the state at rest at ``x0`` (m).
    step : str
        Statements of ``ns_controller_step_ref`` (see above).
    uses_reference : bool
        The step reads ``v_r`` (``Compensator.uses_reference``): the export then has no
        ``ns_controller_step``, whose zero reference velocity would silently be wrong.
    """

    title: str
    types: str
    param_member: str
    state_member: str
    functions: str
    init: str
    step: str
    uses_reference: bool = False
