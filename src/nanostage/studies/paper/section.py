"""The paper study's section of ``report.html``: what was run, the verdicts, the tables."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ...report.html import Figure, Section, escape, params, table
from . import data
from .comparison import PARTLY_FACTOR, VALUE_FACTOR, _fmt, comparison_rows
from .data import PAPER_RESULTS, PaperResult
from .figures import CAPTIONS
from .runs import StudyView

if TYPE_CHECKING:  # pragma: no cover
    from ...stage import Stage

TITLE = "The founding paper's study, reproduced"


def _num(x: Any, digits: int = 4) -> str:
    if isinstance(x, bool) or not isinstance(x, int | float):
        return escape(x)
    return escape(_fmt(float(x), digits))


def _friction_summary(model) -> str:
    """Model name and its parameters; arrays summarised by count and sum."""
    from ...friction import registry

    d = registry.to_dict(model)
    parts = []
    for k, v in d.items():
        if k == "model":
            continue
        if isinstance(v, list):
            arr = np.asarray(v, dtype=float)
            parts.append(f"{k}: {arr.size} values, sum {arr.sum():.4g}")
        elif isinstance(v, float):
            parts.append(f"{k} = {v:.4g}")
        else:
            parts.append(f"{k} = {v}")
    return f"{d['model']} ({'; '.join(parts)})"


def _schedule_text(schedule) -> str:
    from ...compensators import VelocityScaledR

    if isinstance(schedule, VelocityScaledR):
        return (
            f"velocity-scaled: R_k = R min(1 + (|v| / {schedule.reference_velocity:g} m/s)"
            f"^{schedule.exponent:g}, {schedule.max_factor:g})"
        )
    return "constant"


def _observer_items(label: str, config, stage: Stage) -> list[tuple[str, str]]:
    """Q, R, schedule and bandwidth of one tuning (bandwidth: a property of the tuning)."""
    from ...compensators import VelocityScaledR

    q = ", ".join(f"{v:.3g}" for v in config.Q)
    items = [
        (f"{label}: Q", f"diag({q}) (m^2, m^2/s^2, N^2, N^2/s^2 per step)"),
        (f"{label}: R", f"{config.R:.3g} m^2"),
        (f"{label}: R schedule", _schedule_text(config.r_schedule)),
    ]
    try:
        obs = config.build(stage.mass, stage.force_constant, stage.control_period)
        bw = f"{obs.bandwidth_hz():.4g} Hz"
        if isinstance(config.r_schedule, VelocityScaledR):
            v = data.LINEAR_MAX_VELOCITY
            r_cruise = config.R * config.r_schedule.factor(v)
            bw += f" at rest; {obs.bandwidth_hz(r_cruise):.4g} Hz at {v * 1e9:,.0f} nm/s"
    except ValueError as exc:
        bw = f"n/a ({exc})"
    items.append((f"{label}: bandwidth", bw))
    return items


def _stage_items(s: Stage) -> list[tuple[str, str]]:
    items = [
        ("mass", f"{s.mass:g} kg"),
        ("force constant", f"{s.force_constant:g} N/A"),
        ("friction", _friction_summary(s.friction)),
        ("current limit / DAC", f"±{s.current_limit:g} A, {s.dac_bits} bits"),
        (
            "interferometer",
            f"noise {s.sensor_noise * 1e9:g} nm RMS, resolution {s.sensor_resolution * 1e9:g} nm, "
            f"{s.sensor_rate:g} Hz, delay {s.measurement_delay} sample(s)",
        ),
        ("control rate", f"{s.control_rate:g} Hz"),
        ("force noise", f"{s.force_noise:g} N per sensor sample"),
    ]
    if s.offset_current or s.ripple_amplitude:
        items.append(
            (
                "disturbances",
                f"offset {s.offset_current:g} A, ripple {s.ripple_amplitude:g} N "
                f"per {s.ripple_period * 1e3:g} mm",
            )
        )
    return items


def _pid_items(rep: StudyView) -> list[tuple[str, str]]:
    p = rep.pid
    pid_items = [
        ("bandwidth (crossover)", f"{rep.bandwidth_hz:g} Hz"),
        ("kp", f"{p.kp:.4g} A/m"),
        ("ki", f"{p.ki:.4g} A/(m s)"),
        ("kd", f"{p.kd:.4g} A s/m"),
        ("derivative filter", f"{p.derivative_cutoff_hz:.4g} Hz"),
    ]
    if p.nonlinear_gain:
        pid_items.append(
            ("nonlinear gain", f"{p.nonlinear_gain:g} beyond {p.nonlinear_width * 1e9:g} nm")
        )
    return pid_items


def _header(rep: StudyView) -> str:
    pid_items = _pid_items(rep)
    obs_items = _observer_items("constant R", rep.config, rep.stage) + _observer_items(
        "adaptive R", rep.adaptive, rep.stage
    )
    unstable = [o for o in rep.outcomes if not o.stable]
    cycling = [o.spec.name for o in rep.outcomes if o.limit_cycle]
    lost = [o.spec.name for o in rep.outcomes if o.tracking is False]
    stab = (
        "every run stable"
        if not unstable
        else "unstable runs: " + "; ".join(f"{o.spec.name} ({o.reason})" for o in unstable)
    )
    stab += "; in a limit cycle: " + (", ".join(cycling) if cycling else "none")
    stab += "; not tracking: " + (", ".join(lost) if lost else "none")
    if rep.plant is rep.stage or rep.plant.to_dict() == rep.stage.to_dict():
        plant = "<p>The simulated plant is the nominal stage.</p>\n"
    else:
        plant = (
            "<h3>Plant (simulated; the controllers know only the stage above)</h3>\n"
            + params(_stage_items(rep.plant))
            + "\n"
        )
    return (
        f'<p class="meta">seed {escape(rep.seed)} &middot; '
        f"{len(rep.outcomes)} runs &middot; {escape(stab)}</p>\n"
        "<p>A. Amthor, S. Zschaeck, C. Ament, &ldquo;Position control on nanometer scale "
        "based on an adaptive friction compensation scheme&rdquo; (TU Ilmenau), Figs. 3-10, "
        "run on the simulated stage below.</p>\n"
        "<h3>Stage (nominal)</h3>\n" + params(_stage_items(rep.stage)) + "\n" + plant + ""
        "<h3>Controller (PID)</h3>\n" + params(pid_items) + "\n"
        "<h3>Friction observer</h3>\n" + params(obs_items) + "\n"
    )


def _side_by_side_table(reps: Sequence[StudyView], paper_results) -> str:
    """One row per paper result; per stage its figure and verdict."""
    per_stage = [comparison_rows(rep, paper_results) for rep in reps]
    body = []
    for i, r in enumerate(per_stage[0]):
        row = [
            (escape(r["description"]), ""),
            (escape(r["source"]), ""),
            (escape(r["paper_text"]), "num"),
        ]
        for rows in per_stage:
            v = rows[i]["verdict"]
            row += [
                (escape(rows[i]["ours_text"]), ""),
                (escape(v), "verdict-" + v.replace(" ", "-")),
            ]
        row.append((escape(r["rule"]), "meta"))
        body.append(row)
    header = ["result", "paper's source", "paper"]
    for rep in reps:
        header += [f"{rep.label}", f"verdict ({rep.label})"]
    header.append("rule")
    return table("comparison-table", tuple(header), body)


def _counts_text(reps: Sequence[StudyView], paper_results) -> str:
    from .comparison import verdict_counts

    parts = []
    for rep in reps:
        c = verdict_counts(comparison_rows(rep, paper_results))
        parts.append(
            f"{escape(rep.label)}: {c['reproduced']} reproduced, {c['partly']} partly, "
            f"{c['not_reproduced']} not reproduced"
        )
    return f'<p class="meta">Of {len(paper_results)} comparisons: ' + "; ".join(parts) + ".</p>"


def _other_stage(rep: StudyView) -> str:
    return "\n".join(
        [
            f"<h3>The {escape(rep.label)} stage</h3>",
            params(_stage_items(rep.stage)),
            params(_pid_items(rep)),
            _sine_table(rep, f"sine-table-{rep.label}"),
            _linear_table(rep, f"linear-table-{rep.label}"),
        ]
    )


def _comparison_table(rows: Sequence[dict[str, Any]]) -> str:
    body = [
        [
            (escape(r["description"]), ""),
            (escape(r["source"]), ""),
            (escape(r["paper_text"]), "num"),
            (escape(r["ours_text"]), ""),
            (escape(r["verdict"]), "verdict-" + r["verdict"].replace(" ", "-")),
            (escape(r["rule"]), "meta"),
        ]
        for r in rows
    ]
    header = ("result", "paper's source", "paper", "ours", "verdict", "rule")
    return table("comparison-table", header, body)


def _sine_table(rep: StudyView, table_id: str = "sine-table") -> str:
    body = [
        [
            (_num(r["frequency_hz"]), "num"),
            (_num(r["amplitude_nm"]), "num"),
            (escape(r["controller"]), ""),
            (_num(r["nrmse_percent"]), "num"),
            (_num(r["rms_error_nm"]), "num"),
            (_num(r["peak_error_nm"]), "num"),
        ]
        for r in rep.sine_rows()
    ]
    header = ("f (Hz)", "amplitude (nm)", "controller", "NRMSE (%)", "RMS (nm)", "peak (nm)")
    return table(table_id, header, body)


def _linear_table(rep: StudyView, table_id: str = "linear-table") -> str:
    body = [
        [
            (escape(r["controller"]), ""),
            (_num(r["nrmse_percent"]), "num"),
            (_num(r["rms_error_nm"]), "num"),
            (_num(r["peak_error_nm"]), "num"),
            (escape("yes" if r["stable"] else "no"), ""),
        ]
        for r in rep.linear_rows()
    ]
    header = ("controller", "NRMSE (%)", "RMS (nm)", "peak (nm)", "stable")
    return table(table_id, header, body)


def paper_section(
    rep: StudyView,
    figures: Mapping[str, Path],
    paper_results: Sequence[PaperResult] = PAPER_RESULTS,
) -> Section:
    """The study's section: stage, PID, observer, the comparison, the tables, the figures.

    Parameters
    ----------
    rep : StudyView
        The study.
    figures : mapping of str to pathlib.Path
        Figure name to image file, e.g. from
        :func:`~nanostage.studies.paper.figures.save_paper_figures`; captioned from
        :data:`~nanostage.studies.paper.figures.CAPTIONS` (other names are their own).
    paper_results : sequence of PaperResult
        The paper's reported figures to compare against.

    Returns
    -------
    Section
        Its HTML escapes every text.
    """
    others = tuple(getattr(rep, "others", ()))
    if others:
        against = _side_by_side_table((rep, *others), paper_results)
    else:
        against = _comparison_table(comparison_rows(rep, paper_results))
    body = "\n".join(
        [
            _header(rep),
            "<h3>Against the paper</h3>",
            _counts_text((rep, *others), paper_results),
            against,
            '<p class="meta">Verdicts follow fixed rules (the &ldquo;rule&rdquo; column; '
            "<code>nanostage.studies.paper.comparison</code>): a number is reproduced within "
            f"{VALUE_FACTOR:g}x of the paper's and partly within {PARTLY_FACTOR:g}x; a claim "
            "checked case by case is reproduced if it holds in every case and partly if in "
            f"at least half. Sine metrics leave out the first {data.SINE_STARTUP_PERIODS} "
            f"period(s) (start-up) and cover the next {data.SINE_EVALUATED_PERIODS}; the "
            "linear move is evaluated over its whole length.</p>",
            "<h3>Sine sweep</h3>",
            _sine_table(rep),
            "<h3>Linear move</h3>",
            _linear_table(rep),
            *(_other_stage(o) for o in others),
            "<h3>Figures</h3>",
        ]
    )
    figs = tuple(Figure(n, Path(p), CAPTIONS.get(n, n)) for n, p in figures.items())
    return Section(TITLE, body, figs)
