"""The studies: one folder per study, each with its computation, figures and report section.

``paper/`` (the founding paper's runs, the reproduction, its figures and verdicts),
``constant_r/`` (constant vs velocity-scaled R at speed, sliding stability),
``friction_tour/`` and ``tune/``. Each follows the protocol of :mod:`._study`;
:data:`~nanostage.studies.suite.STUDIES` lists the ones ``nanostage reproduce`` runs.
"""

from ._study import Setup, Side, Study, StudyResult  # noqa: F401 - the protocol, see _study
from .controllers import DEFAULT_BANDWIDTH_HZ, Controller, build_controller
from .suite import STUDIES, Reproduced, progress_steps, reproduce, side_from_preset

__all__ = [
    "DEFAULT_BANDWIDTH_HZ",
    "STUDIES",
    "Controller",
    "Reproduced",
    "Setup",
    "Side",
    "build_controller",
    "progress_steps",
    "reproduce",
    "side_from_preset",
]
