"""Every friction compensator on the same stage, trajectories and PID: ``nanostage
compare``. The runs are in :mod:`.runs`, the figures in :mod:`.figures`, the study (the
protocol of :mod:`nanostage.studies._study`) in :mod:`.study`."""

from .runs import CompareCase, CompareOutcome, cases, run_case
from .study import CompareResult, CompareStudy

__all__ = ["CompareCase", "CompareOutcome", "CompareResult", "CompareStudy", "cases", "run_case"]
