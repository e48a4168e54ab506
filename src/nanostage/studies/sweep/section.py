"""The sweep's section of ``report.html`` (a :class:`~nanostage.report.html.Section`)."""

from __future__ import annotations

from typing import Any

from ...report.html import Figure, Section, escape, params, table
from ...report.interactive import Interactive
from .spec import SweepSpec


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def _pct(x: float | None, digits: int = 4) -> str:
    return "-" if x is None else f"{x:.{digits}g}"


def sweep_section(
    spec: SweepSpec,
    summary: dict[str, Any],
    figures: tuple[Figure, ...],
    plots: tuple[Interactive, ...] = (),
) -> Section:
    """The section: what was swept, the NRMSE percentiles per compensator, the reasons
    runs were not stable, and the figures.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    summary : dict
        :func:`~.analysis.summarize`'s result.
    figures : tuple of Figure
        The figures written.
    plots : tuple of Interactive
        Interactive plots (:func:`~.interactive.runs_plot`).

    Returns
    -------
    Section
        Self-contained HTML.
    """
    items = [
        ("spec", spec.source),
        ("spec hash", summary["spec_hash"][:16]),
        (
            "runs",
            f"{summary['runs']} ({spec.plants} plants x {len(spec.compensators)} compensators "
            f"x {len(spec.trajectories)} trajectories)",
        ),
        ("seed", str(spec.seed)),
        ("PID crossover", f"{spec.bandwidth_hz:g} Hz, designed on the nominal stage"),
    ]
    if spec.preset is not None:
        items.insert(1, ("nominal stage", f"preset {spec.preset} (stage and PID design)"))
    if spec.plant is not None:
        nominal, plant = spec.stage.to_dict(), spec.plant.to_dict()
        changed = [k for k in plant if plant[k] != nominal.get(k)] or ["nothing"]
        items.append(("plants' base", "the nominal stage with changed: " + ", ".join(changed)))
    items += [(f"uncertain {n}", d.describe()) for n, d in spec.uncertain]
    parts = [
        "<p>Every sampled plant is run with every compensator on every trajectory; the "
        "controllers (PID and compensators) are designed on the nominal stage only. "
        "Percentiles are of the NRMSE (paper eq. 8) of the stable runs; the unstable "
        "fraction counts every run that diverged, saturated, cycled without tracking "
        "or failed.</p>",
        params(items),
    ]
    header = ["trajectory", "compensator", "runs", "unstable", "p50 %", "p95 %", "p99 %", "max %"]
    rows = []
    for t, by_comp in summary["by_trajectory"].items():
        for c, s in by_comp.items():
            frac = s["unstable_fraction"]
            rows.append(
                [
                    (escape(t), ""),
                    (escape(c), ""),
                    (str(s["runs"]), "num"),
                    ("-" if frac is None else f"{100 * frac:.2f} %", "num"),
                    (_pct(s["p50_nrmse_percent"]), "num"),
                    (_pct(s["p95_nrmse_percent"]), "num"),
                    (_pct(s["p99_nrmse_percent"]), "num"),
                    (_pct(s["max_nrmse_percent"]), "num"),
                ]
            )
    parts.append(table("sweep-summary", header, rows))
    if "margins" in summary:
        parts.append(
            "<h3>Loop margins over the plants</h3><p>Each plant's linear loop under each "
            "compensator (python-control, friction left out, as <code>nanostage "
            "analyze</code>; docs/analysis.md): the disk margin is 0 for an unstable loop; "
            "agreement is how often the linear verdict and the simulated one coincide.</p>"
        )
        header = ["compensator", "plants", "linear unstable", "min disk", "p5 disk"]
        header += ["p50 disk", "max |S|", "agreement"]
        rows_m = []
        for c, m in summary["margins"].items():
            frac, agree = m["linear_unstable_fraction"], m["agreement"]
            rows_m.append(
                [
                    (escape(c), ""),
                    (str(m["plants"]), "num"),
                    ("-" if frac is None else f"{100 * frac:.2f} %", "num"),
                    *((_pct(m[k], 3), "num") for k in ("min_disk_margin", "p5_disk_margin")),
                    (_pct(m["p50_disk_margin"], 3), "num"),
                    (_pct(m["max_peak_sensitivity"], 3), "num"),
                    ("-" if agree is None else f"{100 * agree:.1f} %", "num"),
                ]
            )
        parts.append(table("sweep-margins", header, rows_m))
    if summary["reasons"]:
        reason_rows = [[(escape(r), ""), (str(n), "num")] for r, n in summary["reasons"].items()]
        parts.append("<h3>Why runs were not stable</h3>")
        parts.append(table("sweep-reasons", ["reason", "runs"], reason_rows))
    return Section("Robustness sweep", "\n".join(parts), figures, plots=plots)
