"""Calibration on the founding paper's PID-only results, and the facts it fits.

:func:`calibrate` fits the stage's friction and the PID design to what the paper
measured without the observer (:mod:`.facts`); ``examples/10_calibrate_paper.py`` runs
it and writes the preset ``paper-calibrated`` (:func:`nanostage.presets.load`).
"""

from .facts import PidDesign, fact_table, measure_pid_facts
from .search import PARAMETERS, Calibration, calibrate, evaluate

__all__ = [
    "PARAMETERS",
    "Calibration",
    "PidDesign",
    "calibrate",
    "evaluate",
    "fact_table",
    "measure_pid_facts",
]
