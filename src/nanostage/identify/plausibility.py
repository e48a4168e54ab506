"""Plausibility of an estimate or an identification: signs of a unit error in the log.

A wrong scale of the force column cannot be seen in the fit: IDIM-LS fits ``tau = M ddq +
Fv dq + Fc sign(dq) + offset`` exactly as well with ``tau`` in volts as in newtons, and
every parameter comes out scaled by the same factor (EMPS without its drive gain of
35.15 N/V: M = 2.71 kg instead of 95.1 kg). What can be seen is physics the numbers
break, and these checks return a sentence per broken rule (the command line prints them
as one warning line; the run still succeeds):

- :func:`inertia_against_drive` (an estimate with a given mass): the inertial force
  ``M a`` the estimate implies may not exceed the largest drive force by far, since the
  drive is what accelerates the mass (friction only adds as much again when braking);
  beyond :data:`INERTIA_RATIO` times it the mass or the force scale is wrong;
- :func:`friction_against_weight` (an identification): a Coulomb friction above
  :data:`FRICTION_WEIGHT_RATIO` times the weight ``M g`` is unknown among guided stages
  (preloaded guides on light carriages reach about 1); a position in mm read as m makes
  the mass 1000 times too small and this ratio 1000 times too large.

The scale of a force column (volts or newtons) is judged from the options, in
``nanostage.cli``: see ``command_signal_warning`` there.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .estimate import FrictionEstimate
    from .idim import IDIMResult

#: largest plausible ratio of the inertial force (99th percentile) to the largest drive force
INERTIA_RATIO = 3.0
#: largest plausible Coulomb friction in units of the weight M g
FRICTION_WEIGHT_RATIO = 10.0
G = 9.80665  # m/s^2, standard gravity


def inertia_against_drive(est: FrictionEstimate) -> str | None:
    """A sentence if the inertial force ``M a`` far exceeds the largest drive force.

    ``M a`` is the applied force minus the smoothed friction (the observer's model
    ``k u = M a + F``); its 99th percentile is compared with the largest ``|k u|``.

    Parameters
    ----------
    est : FrictionEstimate
        An estimate with a given mass.

    Returns
    -------
    str or None
        What looks wrong, or None.
    """
    applied = est.applied_force
    inertial = float(np.percentile(np.abs(applied - est.friction_smoothed), 99))
    drive = float(np.max(np.abs(applied)))
    if inertial <= INERTIA_RATIO * drive:
        return None
    ratio = "infinitely" if drive == 0 else f"{inertial / drive:.3g} times"
    return (
        f"with a mass of {est.mass:.4g} kg the inertial force M a reaches {inertial:.4g} N, "
        f"{ratio} the largest drive force {drive:.4g} N, which cannot accelerate it: check "
        "--mass, --position-unit, --time-unit and --force-scale"
    )


def friction_against_weight(idim: IDIMResult) -> str | None:
    """A sentence if the identified Coulomb friction is many times the weight ``M g``.

    Parameters
    ----------
    idim : IDIMResult
        The least-squares identification.

    Returns
    -------
    str or None
        What looks wrong, or None.
    """
    mass = idim.values["mass_kg"]
    fc = idim.values["coulomb_force_n"]
    if mass <= 0 or fc <= FRICTION_WEIGHT_RATIO * mass * G:
        return None
    return (
        f"the Coulomb friction {fc:.4g} N is {fc / (mass * G):.3g} times the weight of the "
        f"identified mass {mass:.4g} kg: check --position-unit and --time-unit (a position "
        "in mm read as m makes the mass 1000 times too small)"
    )
