"""Figures of a measured log that several identification steps share.

The force constant a log's drive needs (:func:`resolve_force_constant`), the quantisation
step of its position (:func:`position_resolution`) and the white noise on it
(:func:`position_noise_std`). The observer tuning, IDIM-LS and the cross-validation all read
them; they sit here, below those modules, so that none imports another's private helper.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _validate as check
from ..io import Log

# quantised if the position steps are whole multiples of the step to this share of it
_QUANT_TOL = 1e-3


def resolve_force_constant(log: Log, force_constant: float | None) -> float:
    """The force per unit of the log's drive input (N/A; 1 for a force log).

    Parameters
    ----------
    log : Log
        The measured log; its ``input_kind`` decides.
    force_constant : float or None
        The motor force constant given (N/A): required for a current log, left out (or
        1) for a force log.

    Returns
    -------
    float
        1 for a force log, else the checked force constant.

    Raises
    ------
    ValueError
        A force constant other than 1 for a force log, none or a non-positive one for a
        current log.
    """
    if log.input_kind == "force":
        if force_constant not in (None, 1.0):
            raise ValueError(
                "force_constant applies to a current log; this log's input is a force "
                f"(leave it out or give 1), got {force_constant!r}"
            )
        return 1.0
    if force_constant is None:
        raise ValueError("force_constant (N/A) is required for a log of motor current")
    return check.positive("force_constant", force_constant, "N/A")


def position_resolution(position: np.ndarray) -> float:
    """Quantisation step of a position record (m), 0 if it is not quantised.

    The step is the smallest non-zero sample-to-sample change; the record counts as
    quantised when every change is a whole multiple of it (to 1e-3 of the step).

    Parameters
    ----------
    position : array_like
        Position samples (m).

    Returns
    -------
    float
        The step ``q`` (m), or 0.
    """
    x = check.array_1d("position", position, min_length=2)
    dx = np.abs(np.diff(x))
    span = float(np.ptp(x))
    moving = dx[dx > 1e-12 * max(span, np.finfo(float).tiny)]
    if moving.size == 0:
        return 0.0
    q = float(moving.min())
    ratio = moving / q
    if np.max(np.abs(ratio - np.round(ratio))) > _QUANT_TOL:
        return 0.0
    return q


def position_noise_std(position: np.ndarray) -> float:
    """Standard deviation of white position noise, from fourth differences (m).

    For white noise of variance ``s^2`` the fourth difference has variance
    ``C(8, 4) s^2 = 70 s^2``. The motion contributes its fourth derivative times
    ``T^4``, i.e. ``(w T)^4`` times its amplitude at frequency ``w``: 1e-8 of it at a
    sixtieth of the sample rate, where a third difference would leave 1e-6, as much as
    nanometre noise on a centimetre stroke. Bursts (jerk at acceleration switches) are
    discounted by the robust scale ``1.4826 MAD``.

    Parameters
    ----------
    position : array_like
        Position samples (m), at least 5.

    Returns
    -------
    float
        ``1.4826 MAD(diff(x, 4)) / sqrt(70)``.
    """
    x = check.array_1d("position", position, min_length=5)
    d4 = np.diff(x, 4)
    mad = float(np.median(np.abs(d4 - np.median(d4))))
    return 1.4826 * mad / math.sqrt(70.0)
