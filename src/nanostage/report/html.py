"""The self-contained HTML report of ``nanostage reproduce``.

:func:`write_report` writes one HTML page with everything inline (CSS, images as base64
data URIs), so it can be mailed or archived as a single file. The comparison with the
paper and its verdict rules live in :mod:`nanostage.report.comparison`.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..experiments import paper
from ..experiments.paper import PAPER_RESULTS, PaperResult
from ..io import atomic_write_text
from .comparison import (  # noqa: F401 - re-exported
    CURE_RATIO,
    FLAT_RATIO,
    NOT_EVALUATED,
    NOT_REPRODUCED,
    PARTLY,
    PARTLY_FACTOR,
    REPRODUCED,
    ROW_KEYS,
    SLIGHT_RATIO,
    VALUE_FACTOR,
    _fmt,
    comparison_rows,
    share_verdict,
    value_verdict,
)

if TYPE_CHECKING:  # pragma: no cover
    from ..experiments.reproduce import Reproduction

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto;
       max-width: 1100px; padding: 0 1em; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.25em; border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
dl.params { display: grid; grid-template-columns: max-content auto; gap: 0.15em 1em; }
dl.params dt { font-weight: 600; }
dl.params dd { margin: 0; }
figure { margin: 1.5em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #444; }
.verdict-reproduced { background: #e3f4e3; }
.verdict-partly { background: #fff4d6; }
.verdict-not-reproduced { background: #fbe0e0; }
.verdict-not-evaluated { background: #eee; }
.meta { color: #555; font-size: 0.9em; }
"""

_MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".svg": "image/svg+xml"}


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _num(x: Any, digits: int = 4) -> str:
    if isinstance(x, bool) or not isinstance(x, int | float):
        return _e(x)
    return _e(_fmt(float(x), digits))


def _table(table_id: str, header: Sequence[str], rows: Sequence[Sequence[tuple[str, str]]]) -> str:
    """An HTML table; each cell is ``(html, css class)``, already escaped."""
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = "\n".join(
        "<tr>" + "".join(f'<td class="{cls}">{cell}</td>' for cell, cls in row) + "</tr>"
        for row in rows
    )
    return (
        f'<table id="{_e(table_id)}">\n<thead><tr>{head}</tr></thead>\n'
        f"<tbody>\n{body}\n</tbody>\n</table>"
    )


def _params(items: Sequence[tuple[str, str]]) -> str:
    inner = "".join(f"<dt>{_e(k)}</dt><dd>{_e(v)}</dd>" for k, v in items)
    return f'<dl class="params">{inner}</dl>'


def _friction_summary(model) -> str:
    """Model name and its parameters; arrays summarised by count and sum."""
    from ..friction import registry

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
    from ..compensators import VelocityScaledR

    if isinstance(schedule, VelocityScaledR):
        return (
            f"velocity-scaled: R_k = R min(1 + (|v| / {schedule.reference_velocity:g} m/s)"
            f"^{schedule.exponent:g}, {schedule.max_factor:g})"
        )
    return "constant"


def _observer_items(label: str, config, stage) -> list[tuple[str, str]]:
    """Q, R, schedule and bandwidth of one tuning (bandwidth: a property of the tuning)."""
    from ..compensators import VelocityScaledR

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
            v = paper.LINEAR_MAX_VELOCITY
            r_cruise = config.R * config.r_schedule.factor(v)
            bw += f" at rest; {obs.bandwidth_hz(r_cruise):.4g} Hz at {v * 1e9:,.0f} nm/s"
    except ValueError as exc:
        bw = f"n/a ({exc})"
    items.append((f"{label}: bandwidth", bw))
    return items


def _header(rep: Reproduction, now: _dt.datetime) -> str:
    from .. import __version__

    s = rep.stage
    p = rep.pid
    stage_items = [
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
        stage_items.append(
            (
                "disturbances",
                f"offset {s.offset_current:g} A, ripple {s.ripple_amplitude:g} N "
                f"per {s.ripple_period * 1e3:g} mm",
            )
        )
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
    obs_items = _observer_items("constant R", rep.config, s) + _observer_items(
        "adaptive R", rep.adaptive, s
    )
    unstable = [o for o in rep.outcomes if not o.stable]
    stab = (
        "every run stable"
        if not unstable
        else "unstable runs: " + "; ".join(f"{o.spec.name} ({o.reason})" for o in unstable)
    )
    return (
        "<h1>nanostage: the founding paper's study, reproduced</h1>\n"
        f'<p class="meta">nanostage {_e(__version__)} &middot; '
        f"{_e(now.strftime('%Y-%m-%d %H:%M:%S UTC'))} &middot; seed {_e(rep.seed)} &middot; "
        f"{len(rep.outcomes)} runs in {rep.wall_time_s:.1f} s &middot; {_e(stab)}</p>\n"
        "<p>A. Amthor, S. Zschaeck, C. Ament, &ldquo;Position control on nanometer scale "
        "based on an adaptive friction compensation scheme&rdquo; (TU Ilmenau), Figs. 3-12, "
        "run on the simulated stage below.</p>\n"
        "<h2>Stage</h2>\n" + _params(stage_items) + "\n"
        "<h2>Controller (PID)</h2>\n" + _params(pid_items) + "\n"
        "<h2>Friction observer</h2>\n" + _params(obs_items) + "\n"
    )


def _verdict_class(verdict: str) -> str:
    return "verdict-" + verdict.replace(" ", "-")


def _comparison_table(rows: Sequence[dict[str, Any]]) -> str:
    body = [
        [
            (_e(r["description"]), ""),
            (_e(r["source"]), ""),
            (_e(r["paper_text"]), "num"),
            (_e(r["ours_text"]), ""),
            (_e(r["verdict"]), _verdict_class(r["verdict"])),
            (_e(r["rule"]), "meta"),
        ]
        for r in rows
    ]
    header = ("result", "paper's source", "paper", "ours", "verdict", "rule")
    return _table("comparison-table", header, body)


def _sine_table(rep: Reproduction) -> str:
    body = [
        [
            (_num(r["frequency_hz"]), "num"),
            (_num(r["amplitude_nm"]), "num"),
            (_e(r["controller"]), ""),
            (_num(r["nrmse_percent"]), "num"),
            (_num(r["rms_error_nm"]), "num"),
            (_num(r["peak_error_nm"]), "num"),
        ]
        for r in rep.sine_rows()
    ]
    header = ("f (Hz)", "amplitude (nm)", "controller", "NRMSE (%)", "RMS (nm)", "peak (nm)")
    return _table("sine-table", header, body)


def _linear_table(rep: Reproduction) -> str:
    body = [
        [
            (_e(r["controller"]), ""),
            (_num(r["nrmse_percent"]), "num"),
            (_num(r["rms_error_nm"]), "num"),
            (_num(r["peak_error_nm"]), "num"),
            (_e("yes" if r["stable"] else "no"), ""),
        ]
        for r in rep.linear_rows()
    ]
    header = ("controller", "NRMSE (%)", "RMS (nm)", "peak (nm)", "stable")
    return _table("linear-table", header, body)


def _figure(name: str, path: Path, caption: str) -> str:
    path = Path(path)
    mime = _MIME.get(path.suffix.lower())
    if mime is None:
        raise ValueError(
            f"figure {name!r}: cannot embed {path.name}, expected one of {', '.join(_MIME)}"
        )
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (
        f'<figure id="{_e(name)}">\n<img alt="{_e(name)}" src="data:{mime};base64,{data}">\n'
        f"<figcaption><b>{_e(name)}</b>: {_e(caption)}</figcaption>\n</figure>"
    )


def write_report(
    rep: Reproduction,
    figures: dict[str, Path],
    path: Path,
    *,
    paper_results: Sequence[PaperResult] = PAPER_RESULTS,
    notes: list[str] | None = None,
    extra_sections: list[tuple[str, str]] | None = None,
) -> Path:
    """Write the study as one self-contained HTML page (inline CSS, images as data URIs).

    The page holds: a header (nanostage version, UTC time, the stage, the PID gains and
    bandwidth, the observer tunings with their bandwidths), the comparison with the paper
    (:func:`comparison_rows`), the notes, the figures with captions, the sine table
    (one row per run) and the linear-move table, then the extra sections. Every text
    is escaped; the file is written atomically and loads nothing from elsewhere.

    Parameters
    ----------
    rep : Reproduction
        The study.
    figures : dict of str to pathlib.Path
        Figure name to image file (PNG, JPEG or SVG), e.g. from
        :func:`~nanostage.report.paper_figures.save_paper_figures`; shown in this order,
        captioned from :data:`~nanostage.report.paper_figures.CAPTIONS` (by name; other
        names are their own caption).
    path : pathlib.Path
        Destination HTML file; its folder must exist.
    paper_results : sequence of PaperResult
        The paper's reported figures to compare against.
    notes : list of str, optional
        Paragraphs of plain text (escaped), e.g. on the calibration of the stage.
    extra_sections : list of (str, str), optional
        ``(title, html)`` sections appended at the end. The title is escaped; the HTML is
        inserted verbatim and must itself be self-contained (the caller's responsibility).

    Returns
    -------
    pathlib.Path
        The file written.

    Examples
    --------
    >>> from nanostage.experiments.reproduce import reproduce  # doctest: +SKIP
    >>> from nanostage.report.paper_figures import save_paper_figures  # doctest: +SKIP
    >>> rep = reproduce()  # doctest: +SKIP
    >>> write_report(rep, save_paper_figures(rep, Path("out")), Path("out/report.html"))
    ... # doctest: +SKIP
    """
    from ..experiments.constant_r import CAPTION as CONSTANT_R_CAPTION
    from ..experiments.constant_r import FIGURE_NAME as CONSTANT_R_FIGURE
    from .paper_figures import CAPTIONS

    captions = {**CAPTIONS, CONSTANT_R_FIGURE: CONSTANT_R_CAPTION}

    now = _dt.datetime.now(_dt.UTC)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        "<title>nanostage reproduction of the founding paper</title>",
        f"<style>{_CSS}</style>",
        "</head>",
        "<body>",
        _header(rep, now),
        "<h2>Against the paper</h2>",
        _comparison_table(comparison_rows(rep, paper_results)),
        '<p class="meta">Verdicts follow fixed rules (the &ldquo;rule&rdquo; column; '
        "<code>nanostage.report.html</code>): a number is reproduced within "
        f"{VALUE_FACTOR:g}x of the paper's and partly within {PARTLY_FACTOR:g}x; a claim "
        "checked case by case is reproduced if it holds in every case and partly if in at "
        f"least half. Sine metrics leave out the first {paper.SINE_STARTUP_PERIODS} "
        f"period(s) (start-up) and cover the next {paper.SINE_EVALUATED_PERIODS}; the "
        "linear move is evaluated over its whole length.</p>",
    ]
    if notes:
        parts.append("<h2>Notes</h2>")
        parts += [f"<p>{_e(n)}</p>" for n in notes]
    if figures:
        parts.append("<h2>Figures</h2>")
        parts += [_figure(n, p, captions.get(n, n)) for n, p in figures.items()]
    parts += [
        "<h2>Sine sweep</h2>",
        _sine_table(rep),
        "<h2>Linear move</h2>",
        _linear_table(rep),
    ]
    for title, body in extra_sections or []:
        parts += [f"<h2>{_e(title)}</h2>", body]
    parts += ["</body>", "</html>", ""]
    return atomic_write_text(path, "\n".join(parts))
