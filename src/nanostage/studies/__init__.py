"""The studies: one folder per study, each with its computation, figures and report section.

``paper/`` (the founding paper's runs, the reproduction, its figures and verdicts),
``constant_r/`` (constant vs velocity-scaled R at speed, sliding stability),
``friction_tour/`` and ``tune/``. Each follows the protocol of :mod:`._study`;
:data:`~nanostage.studies.suite.STUDIES` lists the ones ``nanostage reproduce`` runs.
"""

import importlib
from typing import Any

# The names load on first use (PEP 562): ``from nanostage.studies.controllers import ...``
# (what ``nanostage simulate`` needs) does not import every study, its figures and the
# report.
_NAMES = {
    "Setup": "._study",
    "Side": "._study",
    "Study": "._study",
    "StudyResult": "._study",
    "DEFAULT_BANDWIDTH_HZ": ".controllers",
    "Controller": ".controllers",
    "build_controller": ".controllers",
    "STUDIES": ".suite",
    "Reproduced": ".suite",
    "progress_steps": ".suite",
    "reproduce": ".suite",
    "side_from_preset": ".suite",
}


def __getattr__(name: str) -> Any:
    if name in _NAMES:
        value = getattr(importlib.import_module(_NAMES[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_NAMES))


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
