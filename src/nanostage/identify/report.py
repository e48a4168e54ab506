"""The identification report as HTML, in the same page style as ``nanostage reproduce``.

:func:`identification_sections` turns an :class:`~nanostage.identify.pipeline.Identification`
into :class:`~nanostage.report.html.Section` objects (what was read and how it was
filtered, one table per model with standard errors, the cross-validation, the figures);
:func:`write_identification_report` writes them as one self-contained page with
:func:`~nanostage.report.html.write_page`. Presentation only: nothing is fitted here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..report.html import Figure, Section, escape, number, params, table

if TYPE_CHECKING:  # pragma: no cover
    from .pipeline import Identification

TITLE = "nanostage identify: mass and friction from a measured log"


def _value(x: float | None, digits: int = 5) -> str:
    if x is None or not math.isfinite(x):
        return "not identified"
    return escape(number(float(x), digits))


def _overview(ident: Identification, stage_model: str, warnings: Sequence[str]) -> Section:
    d = ident.to_dict()
    log = ident.log
    v = ident.idim.values
    items = [
        ("log", f"{log.source}: {log.n_samples} samples at {number(1 / log.period)} Hz"),
        ("input", log.input_kind),
        (
            "derivative filter",
            f"Butterworth order {ident.idim.order}, zero phase, cutoff "
            f"{number(ident.idim.cutoff_hz)} Hz ({d['idim']['filter']['rule']})",
        ),
        (
            "IDIM-LS speed threshold",
            f"samples slower than {number(ident.idim.velocity_threshold, 3)} m/s left out",
        ),
        (
            "observer",
            f"Q = diag({', '.join(number(q, 3) for q in ident.estimate.config.Q)}), "
            f"R = {number(ident.estimate.config.R, 4)} m^2",
        ),
        ("stage.toml", f"the {stage_model} model"),
    ]
    lead = (
        f'<p class="lead">IDIM-LS: M = {_value(v["mass_kg"])} kg, Fv = '
        f"{_value(v['viscous_n_s_per_m'])} N s/m, Fc = {_value(v['coulomb_force_n'])} N, "
        f"offset = {_value(v['offset_n'], 4)} N.</p>"
    )
    if warnings:
        lead += "".join(
            f'<p class="verdict-not-reproduced"><b>warning:</b> {escape(w)}</p>' for w in warnings
        )
    return Section("What was identified", params(items), anchor="overview", lead=lead)


def _models(ident: Identification) -> Section:
    d = ident.to_dict()
    parts = []
    for name, fit in ident.fits.items():
        note = f"; on a bound: {', '.join(fit.at_bound)}" if fit.at_bound else ""
        parts.append(
            f'<h3 id="model-{escape(name)}">{escape(name)}</h3>\n<p>{escape(fit.method)}; RMS '
            f"residual {_value(fit.rms_residual, 4)} N over {fit.n_samples} samples"
            f"{escape(note)}.</p>"
        )
        rows = [
            [
                (f"<code>{escape(key)}</code>", ""),
                (_value(entry["value"], 6), "num"),
                (_value(entry["std_error"], 3), "num"),
            ]
            for key, entry in d["models"][name]["parameters"].items()
        ]
        parts.append(table(f"params-{name}", ("parameter", "value", "standard error"), rows))
    return Section("Fitted models", "\n".join(parts), anchor="models")


def _validation(ident: Identification) -> Section | None:
    if not ident.validations:
        return None
    rows = [
        [
            (escape(name), ""),
            (_value(val.rms_error, 4), "num"),
            (_value(100 * val.relative_error, 4), "num"),
            (_value(val.fit_percent, 4), "num"),
            (_value(val.rms_error_filtered, 4), "num"),
        ]
        for name, val in ident.validations.items()
    ]
    source = next(iter(ident.validations.values())).source
    body = (
        "<p>Force predicted from the validation log's measured motion, "
        "<code>M ddq + F_model(dq) + offset</code>, against the measured force "
        f"(validation log: <code>{escape(source)}</code>).</p>\n"
        + table(
            "validation-table",
            (
                "model",
                "RMS error (N)",
                "relative error (%)",
                "fit (%)",
                "RMS error vs low-passed force (N)",
            ),
            rows,
        )
    )
    return Section("Cross-validation (inverse dynamics)", body, anchor="validation")


def identification_sections(
    ident: Identification,
    figures: Mapping[str, Path],
    stage_model: str,
    warnings: Sequence[str] = (),
) -> list[Section]:
    """The report's sections: overview (with warnings), models, validation, figures.

    Parameters
    ----------
    ident : Identification
        The result.
    figures : mapping of str to pathlib.Path
        Caption to the PNG written (embedded in the page).
    stage_model : str
        The model written to ``stage.toml``.
    warnings : sequence of str
        Plausibility warnings, shown at the top.

    Returns
    -------
    list of Section
        In page order.
    """
    sections = [_overview(ident, stage_model, warnings), _models(ident)]
    validation = _validation(ident)
    if validation is not None:
        sections.append(validation)
    figs = tuple(Figure(Path(p).stem, Path(p), caption) for caption, p in figures.items())
    sections.append(Section("Figures", "", figs, anchor="figures"))
    return sections


def write_identification_report(
    path: Path,
    ident: Identification,
    figures: Mapping[str, Path],
    stage_model: str,
    warnings: Sequence[str] = (),
    *,
    meta: str = "",
) -> Path:
    """Write the identification report as one self-contained HTML page.

    Parameters
    ----------
    path : pathlib.Path
        Destination (``report.html``).
    ident : Identification
        The result.
    figures : mapping of str to pathlib.Path
        Caption to the PNG written.
    stage_model : str
        The model written to ``stage.toml``.
    warnings : sequence of str
        Plausibility warnings, shown at the top.
    meta : str
        A line under the title (e.g. the version).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from ..report.html import write_page

    sections = identification_sections(ident, figures, stage_model, warnings)
    return write_page(Path(path), TITLE, sections, meta=meta)
