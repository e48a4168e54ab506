"""Loop margins of the compared compensators, from the linear analysis
(:mod:`nanostage.analysis`) on the nominal stage: ``margins.csv`` and a table of the
report section."""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping
from typing import Any

from ...analysis import analyze, loop_label
from ...control import PID
from ...stage import Stage
from ..controllers import build_compensator

#: columns of margins.csv
MARGIN_COLUMNS = (
    "compensator",
    "loop",
    "speed_mm_s",
    "crossover_hz",
    "phase_margin_deg",
    "gain_margin_db",
    "disk_margin",
    "peak_sensitivity",
    "stable",
)


def loop_margins(
    compensators: tuple[str, ...],
    stage: Stage,
    bandwidth_hz: float,
    pid_options: Mapping[str, float] | None = None,
) -> list[dict[str, Any]]:
    """One row per analysed loop of each compensator kind (``"none"``: the PID alone).

    The PID and each compensator are those the comparison simulates, designed on the
    nominal ``stage`` and analysed on it (friction left out, the loop's delays in):
    :func:`nanostage.analysis.analyze`. A velocity- or reference-scaled R gives one
    loop per frozen speed (:data:`~nanostage.analysis.DEFAULT_SPEEDS`).

    Parameters
    ----------
    compensators : tuple of str
        Kinds of :func:`~nanostage.studies.controllers.compensator_kinds`.
    stage : Stage
        The nominal stage.
    bandwidth_hz : float
        PID crossover (Hz).
    pid_options : mapping, optional
        Further arguments of :meth:`PID.for_stage` (a preset's), as the runs take them.

    Returns
    -------
    list of dict
        Rows with the keys :data:`MARGIN_COLUMNS` (``inf`` and NaN as None).
    """
    pid = PID.for_stage(stage, bandwidth_hz, **dict(pid_options or {}))
    built = [(k, build_compensator(k, stage)) for k in compensators if k != "none"]
    result = analyze(stage, pid, [c for _, c in built])
    loops = list(result.loops)
    kinds = _owners(loops, built)
    rows = []
    for kind, loop in zip(kinds, loops, strict=True):
        if kind == "none" and "none" not in compensators:
            continue
        m = loop.metrics()
        rows.append(
            {
                "compensator": kind,
                "loop": loop.label,
                "speed_mm_s": 1e3 * loop.speed,
                **{key: m[key] for key in MARGIN_COLUMNS[3:]},
            }
        )
    return rows


def _owners(loops, built) -> list[str]:
    """The kind each loop belongs to: ``none`` for the first, then each compensator's
    loops in order (its label, before the frozen speed, names it)."""
    out = ["none"]
    i = 1
    for kind, comp in built:
        stem = loop_label(comp, 0.0).split(" @ ")[0]
        while i < len(loops) and loops[i].label.split(" @ ")[0] == stem:
            out.append(kind)
            i += 1
    return out


def margins_csv(rows: list[dict[str, Any]]) -> str:
    """margins.csv as text (columns :data:`MARGIN_COLUMNS`; empty cell for None)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=MARGIN_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow(
            {
                k: ("" if v is None else f"{v:.6g}" if isinstance(v, float) else v)
                for k, v in row.items()
            }
        )
    return buf.getvalue()
