"""The paper study's section of ``report.html``: what was run, the verdicts, the tables.

Presentation only: the rows and their verdicts come from
:func:`~nanostage.studies.paper.comparison.comparison_rows`; this module counts them,
links each row to the figures its source cites and to an explanation where one is known
(:data:`WHY`), and lays out the tables.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ...report.html import Figure, Section, escape, number, params, table
from .._study import CONSTANT_R_ANCHOR
from . import data
from .comparison import (
    NOT_EVALUATED,
    PARTLY_FACTOR,
    REPRODUCED,
    VALUE_FACTOR,
    comparison_rows,
    verdict_counts,
)
from .compensators import COMPENSATOR_CAPTIONS
from .data import PAPER_RESULTS, PaperResult
from .figures import CAPTIONS
from .interactive import interactive_traces
from .runs import StudyView

if TYPE_CHECKING:  # pragma: no cover
    from ...stage import Stage

TITLE = "The founding paper's study: our results beside the paper's"
#: the section's ``id`` on the page
ANCHOR = "paper"


def _num(x: Any, digits: int = 4) -> str:
    return escape(number(x, digits))


def _verdict_class(verdict: str) -> str:
    return "verdict-" + verdict.replace(" ", "-")


# -- why a verdict is what it is -----------------------------------------------------------
def _absolute(row: dict[str, Any]) -> str:
    ours, paper = row.get("ours"), row.get("paper")
    factor = ""
    if isinstance(ours, int | float) and isinstance(paper, int | float) and ours > 0:
        ratio = paper / ours
        way = "lower" if ratio > 1 else "higher"
        factor = f"Ours is {number(max(ratio, 1 / ratio), 2)}x {way} than the paper's. "
    return escape(
        factor + "An absolute error depends on what the paper does not state: the PID-only "
        "NRMSE follows (static friction / mass) / crossover^3 (docs/calibration.md, "
        "'Sensitivity of the headline case'). With catalogue friction of a ball-guided slider "
        "and an 80 Hz crossover the error is far below the paper's; its 8.42 % would need a "
        "PID near 30 Hz or about ten times that friction, neither supported by a source, and "
        "nothing was tuned to reach it. The improvement ratio, in which these cancel, is the "
        "comparable figure (the NRMSE-ratio row)."
    )


def _pid_frequency(row: dict[str, Any]) -> str:
    return escape(
        "Here the PID's rejection of the friction disturbance (its integral action) falls as "
        "the frequency rises, so its NRMSE grows with the frequency; what kept the paper's "
        "flat is not known (docs/calibration.md, 'What is and is not reproduced')."
    )


def _kf_frequency(row: dict[str, Any]) -> str:
    return escape(
        "The observer follows the friction only up to its bandwidth (about 29 Hz with the "
        "paper's Q and R), so its error grows with the frequency as the paper says; here the "
        "rise is larger than the paper's 'slightly', hence partly."
    )


def _constant_r(row: dict[str, Any]) -> str:
    return (
        escape(
            "The default stage's friction is flat at the cruise speed, so the constant-R loop "
            "does not oscillate. The constant-R study below shows the conditions under which it "
            "does (friction falling with speed at cruise, a PID near the observer's bandwidth) "
            "and that the velocity-scaled R cures it: "
        )
        + f'<a href="#{CONSTANT_R_ANCHOR}">Constant R at speed</a>.'
    )


def _linear_ratio(row: dict[str, Any]) -> str:
    return (
        escape(
            "The linear move's gain depends on the friction at the cruise speed and near the "
            "reversals, which the paper does not give; a reconstruction that reproduces the "
            "constant-R oscillation gives about 10x (docs/calibration.md). No cause of the "
            "remaining gap is established. See also "
        )
        + f'<a href="#{CONSTANT_R_ANCHOR}">Constant R at speed</a>.'
    )


#: row key -> what explains its verdict (HTML from the row); keys without an entry show
#: "no established explanation" when not reproduced
WHY: dict[str, Callable[[dict[str, Any]], str]] = {
    "sine_pid": _absolute,
    "sine_kf": _absolute,
    "trend_pid_frequency": _pid_frequency,
    "trend_kf_frequency": _kf_frequency,
    "constant_r_oscillation": _constant_r,
    "linear_ratio_adaptive": _linear_ratio,
}


def _why_id(row: dict[str, Any]) -> str:
    return f"why-{row['key']}"


def _why_cell(row: dict[str, Any]) -> str:
    if row["key"] in WHY:
        return f'<a href="#{escape(_why_id(row))}">why</a>'
    if row["verdict"] == REPRODUCED:
        return "&mdash;"
    return "no established explanation"


def _why_list(rows: Sequence[dict[str, Any]]) -> str:
    items = [
        f'<dt id="{escape(_why_id(r))}">{escape(r["description"])} '
        f'(<span class="{_verdict_class(r["verdict"])}">{escape(r["verdict"])}</span>)</dt>'
        f"<dd>{WHY[r['key']](r)}</dd>"
        for r in rows
        if r["key"] in WHY
    ]
    return f'<dl class="why" id="why">{"".join(items)}</dl>' if items else ""


# -- figure links ----------------------------------------------------------------------------
def cited_figures(source: str) -> list[int]:
    """The figure numbers a source text cites: ``"Figs. 8-10"`` -> ``[8, 9, 10]``.

    Parameters
    ----------
    source : str
        The ``source`` of a comparison row.

    Returns
    -------
    list of int
        Figure numbers, in order, without repeats.

    Examples
    --------
    >>> cited_figures("Fig. 4, Table"), cited_figures("Figs. 8-10 (about 20x)")
    ([4], [8, 9, 10])
    """
    found: list[int] = []
    for match in re.finditer(r"Figs?\.\s*(\d+)(?:\s*[-\u2013]\s*(\d+))?((?:\s*,\s*\d+)*)", source):
        lo = int(match.group(1))
        hi = int(match.group(2)) if match.group(2) else lo
        numbers = list(range(lo, hi + 1)) + [int(n) for n in re.findall(r"\d+", match.group(3))]
        found += [n for n in numbers if n not in found]
    return found


def _source_cell(source: str, figure_names: Sequence[str]) -> str:
    links = []
    for n in cited_figures(source):
        for name in figure_names:
            if name.startswith(f"fig{n:02d}_"):
                links.append(f'<a href="#{escape(name)}">Fig. {n}</a>')
    text = escape(source)
    return text + (" &rarr; " + ", ".join(links) if links else "")


def lead_html(rows: Sequence[dict[str, Any]]) -> str:
    """The verdict counts for the top of the page, linked to the comparison table.

    Parameters
    ----------
    rows : sequence of dict
        Comparison rows.

    Returns
    -------
    str
        A paragraph.
    """
    counts = {k.replace("_", " "): n for k, n in verdict_counts(rows).items()}
    spans = " ".join(
        f'<span class="{_verdict_class(v)}">{n} {escape(v)}</span>'
        for v, n in counts.items()
        if n or v != NOT_EVALUATED
    )
    return (
        f'<p class="lead counts">Of the paper\'s {len(rows)} reported results: {spans}. '
        '<a href="#comparison-table">The comparison</a> gives each verdict its rule and, '
        'where known, <a href="#why">why</a>.</p>'
    )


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


def _side_by_side_table(
    reps: Sequence[StudyView], paper_results, figure_names: Sequence[str] = ()
) -> str:
    """One row per paper result; per stage its figure and verdict."""
    per_stage = [comparison_rows(rep, paper_results) for rep in reps]
    body = []
    for i, r in enumerate(per_stage[0]):
        row = [
            (escape(r["description"]), "wide"),
            (_source_cell(r["source"], figure_names), ""),
            (escape(r["paper_text"]), "num"),
        ]
        for rows in per_stage:
            v = rows[i]["verdict"]
            row += [
                (escape(rows[i]["ours_text"]), ""),
                (escape(v), _verdict_class(v)),
            ]
        row += [(_why_cell(r), ""), (escape(r["rule"]), "meta rule")]
        body.append(row)
    header = ["result", "paper's source", "paper"]
    for rep in reps:
        header += [f"{rep.label}", f"verdict ({rep.label})"]
    header += ["why", "rule"]
    return table("comparison-table", tuple(header), body)


def _counts_text(reps: Sequence[StudyView], paper_results) -> str:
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


def _comparison_table(rows: Sequence[dict[str, Any]], figure_names: Sequence[str] = ()) -> str:
    body = [
        [
            (escape(r["description"]), "wide"),
            (_source_cell(r["source"], figure_names), ""),
            (escape(r["paper_text"]), "num"),
            (escape(r["ours_text"]), "wide"),
            (escape(r["verdict"]), _verdict_class(r["verdict"])),
            (_why_cell(r), ""),
            (escape(r["rule"]), "meta rule"),
        ]
        for r in rows
    ]
    header = ("result", "paper's source", "paper", "ours", "verdict", "why", "rule")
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
    header = (
        "frequency (Hz)",
        "amplitude (nm)",
        "controller",
        "NRMSE (%)",
        "RMS error (nm)",
        "peak error (nm)",
    )
    return table(table_id, header, body)


def _linear_table(rep: StudyView, table_id: str = "linear-table") -> str:
    body = [
        [
            (escape(r["controller"]), ""),
            (_num(r["nrmse_percent"]), "num"),
            (_num(r["rms_error_nm"]), "num"),
            (_num(r["peak_error_nm"]), "num"),
            (_num(bool(r["stable"])), ""),
        ]
        for r in rep.linear_rows()
    ]
    header = ("controller", "NRMSE (%)", "RMS error (nm)", "peak error (nm)", "stable")
    return table(table_id, header, body)


def _compensators_note(rep: StudyView) -> list[str]:
    kinds = tuple(getattr(rep, "compensators", ()))
    if not kinds:
        return []
    names = ", ".join(f"<code>{escape(k)}</code>" for k in kinds)
    return [
        f'<p class="meta">Beside the paper\'s controllers the tables list {names}: the same '
        "sines and move with the same PID, each compensator its kind's default design on the "
        "nominal stage (the DOB and the ESO matched to the Kalman observer's disturbance "
        "bandwidth; <code>nanostage tune --compensator KIND</code> tunes one). They are not "
        "part of the verdicts, which are about the paper's controllers.</p>"
    ]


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
    rows = comparison_rows(rep, paper_results)
    others = tuple(getattr(rep, "others", ()))
    if others:
        against = _side_by_side_table((rep, *others), paper_results, list(figures))
    else:
        against = _comparison_table(rows, list(figures))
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
            "<h3>Why</h3>",
            _why_list(rows),
            "<h3>Sine sweep</h3>",
            _sine_table(rep),
            "<h3>Linear move</h3>",
            _linear_table(rep),
            *_compensators_note(rep),
            *(_other_stage(o) for o in others),
            "<h3>Figures</h3>",
            '<p class="meta">Click a figure to enlarge it; the interactive traces follow the '
            "figures.</p>",
        ]
    )
    captions = {**CAPTIONS, **COMPENSATOR_CAPTIONS}
    figs = tuple(Figure(n, Path(p), captions.get(n, n)) for n, p in figures.items())
    return Section(
        TITLE,
        body,
        figs,
        anchor=ANCHOR,
        lead=lead_html(rows),
        plots=tuple(interactive_traces(rep)),
    )
