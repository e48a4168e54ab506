"""One self-contained HTML page from the sections it is handed.

:func:`write_page` writes a title, the sections' leads (e.g. verdict counts), a table of
contents, then each :class:`Section` (its heading, its HTML body, its figures with
captions, its interactive plots), with the CSS inline, the images as base64 data URIs and
plotly.js inlined once when a section has an interactive plot, so the page can be mailed
or archived as one file and opened offline. It knows no study: every study renders its own
section (see :mod:`nanostage.studies`); the helpers here (:func:`table`, :func:`params`,
:func:`escape`, :func:`number`) are for them.

Layout: tables scroll inside their own box and images shrink to the page, so a phone
(390 px) shows the page no wider than its screen; a click on a figure enlarges it (CSS
``:target``, no script) and a click anywhere closes it again.
"""

from __future__ import annotations

import base64
import html
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..io import atomic_write_text
from .interactive import Interactive, plotly_script

CSS = """
*, *::before, *::after { box-sizing: border-box; }
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto;
       max-width: 1100px; padding: 0 1em; color: #222; line-height: 1.45;
       overflow-wrap: break-word; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.25em; border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 2em; }
h3 { font-size: 1.05em; margin-top: 1.5em; }
a { color: #1558b0; }
code { overflow-wrap: anywhere; }
.table-scroll { overflow-x: auto; max-width: 100%; margin: 0.8em 0;
                -webkit-overflow-scrolling: touch; }
table { border-collapse: collapse; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.rule { min-width: 18em; }
td.wide { min-width: 10em; }
/* on a narrow screen a wide table keeps readable columns and scrolls in its box */
@media (max-width: 600px) { td, th { min-width: 6.5em; } td.num { min-width: 0; } }
dl.params { display: grid; grid-template-columns: max-content minmax(0, 1fr); gap: 0.15em 1em; }
dl.params dt { font-weight: 600; }
dl.params dd { margin: 0; min-width: 0; }
dl.why dt { font-weight: 600; margin-top: 0.6em; }
dl.why dd { margin-left: 1.2em; }
figure { margin: 1.5em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; cursor: zoom-in; }
figcaption { font-size: 0.9em; color: #444; }
.zoom .close { display: none; }
.zoom:target { position: fixed; inset: 0; z-index: 100; overflow: auto;
               background: rgba(20, 20, 20, 0.92); padding: 2.5em 0.5em; text-align: center; }
.zoom:target a.open { pointer-events: none; }
.zoom:target img { max-width: none; width: auto; cursor: zoom-out; position: relative;
                   z-index: 2; background: #fff; }
.zoom:target .close { display: block; position: fixed; inset: 0; z-index: 1;
                      color: #fff; text-decoration: none; font-size: 1.6em;
                      text-align: right; padding: 0.2em 0.6em; }
.plot { width: 100%; min-height: 420px; }
nav.toc { background: #f7f7f7; border: 1px solid #e2e2e2; padding: 0.5em 1em; margin: 1em 0; }
nav.toc ul { margin: 0.2em 0; padding-left: 1.2em; }
nav.toc li { margin: 0.1em 0; }
nav.toc ul ul { font-size: 0.9em; }
.lead { font-size: 1.05em; }
.counts span { display: inline-block; padding: 0.1em 0.5em; margin: 0.1em 0.2em 0.1em 0;
               border-radius: 0.3em; white-space: nowrap; }
.verdict-reproduced { background: #e3f4e3; }
.verdict-partly { background: #fff4d6; }
.verdict-not-reproduced { background: #fbe0e0; }
.verdict-not-evaluated { background: #eee; }
.meta { color: #555; font-size: 0.9em; }
@media (max-width: 600px) {
  body { margin: 1em auto; padding: 0 0.6em; }
  h1 { font-size: 1.3em; }
  dl.params { grid-template-columns: minmax(0, 1fr); }
  dl.params dd { margin: 0 0 0.4em 0.8em; }
  .plot { min-height: 360px; }
}
"""

_MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".svg": "image/svg+xml"}


@dataclass(frozen=True)
class Figure:
    """An image file and its caption.

    Parameters
    ----------
    name : str
        Short identifier (the figure's ``id`` on the page).
    path : pathlib.Path
        PNG, JPEG or SVG file.
    caption : str
        Plain text shown under the image (escaped).
    """

    name: str
    path: Path
    caption: str


@dataclass(frozen=True)
class Section:
    """What a study contributes to the page: a heading, an HTML body, figures and plots.

    Parameters
    ----------
    title : str
        Heading (plain text, escaped).
    body : str
        HTML inserted verbatim; it must be self-contained and escape its own text.
    figures : tuple of Figure
        Shown after the body, in order.
    anchor : str
        The heading's ``id`` (what links and the table of contents point to); the
        title's :func:`slug` if empty.
    lead : str
        HTML shown at the top of the page, under the title (e.g. verdict counts); "" for
        none. Self-contained and escaped, like ``body``.
    plots : tuple of Interactive
        Interactive plots (zoom, pan, hover), shown after the figures.
    """

    title: str
    body: str
    figures: tuple[Figure, ...] = ()
    anchor: str = ""
    lead: str = ""
    plots: tuple[Interactive, ...] = ()

    @property
    def id(self) -> str:
        """The heading's ``id``: ``anchor``, or the title's slug."""
        return self.anchor or slug(self.title)

    @classmethod
    def from_text(cls, title: str, paragraphs: Sequence[str]) -> Section:
        """A section of plain-text paragraphs (escaped), e.g. notes.

        Parameters
        ----------
        title : str
            Heading.
        paragraphs : sequence of str
            Plain text, one paragraph each.

        Returns
        -------
        Section
            The section, without figures.
        """
        return cls(title, "\n".join(f"<p>{escape(p)}</p>" for p in paragraphs))


def slug(text: str) -> str:
    """An ``id`` from a title: lower case, runs of other characters as one ``-``.

    Parameters
    ----------
    text : str
        A title.

    Returns
    -------
    str
        E.g. ``"constant-r-at-speed"`` for ``"Constant R at speed"``.
    """
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


def number(x: Any, digits: int = 4) -> str:
    """A number in ``digits`` significant digits, written out where that is exact.

    ``10000`` reads ``10000``, not ``1e+04``; a very large or small value keeps its
    exponent (``1.3e-05``); an integer is written whole; a bool reads ``yes``/``no``.

    Parameters
    ----------
    x : object
        A number (anything else is returned as ``str(x)``).
    digits : int
        Significant digits.

    Returns
    -------
    str
        The text (not escaped).

    Examples
    --------
    >>> number(10000.0), number(0.58661), number(1.3e-05), number(True)
    ('10000', '0.5866', '1.3e-05', 'yes')
    """
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if not isinstance(x, float):
        return str(x)
    if not math.isfinite(x):
        return str(x)
    text = f"{x:.{digits}g}"
    if "e" in text and 1e-3 <= abs(x) < 10**digits * 100:
        # within six orders the plain form is shorter to read than the exponent
        decimals = max(0, digits - 1 - math.floor(math.log10(abs(x))))
        text = f"{x:.{decimals}f}"
    return text


def escape(x: Any) -> str:
    """``str(x)`` escaped for HTML text and attributes.

    Parameters
    ----------
    x : object
        Anything printable.

    Returns
    -------
    str
        The escaped text.
    """
    return html.escape(str(x), quote=True)


def table(table_id: str, header: Sequence[str], rows: Sequence[Sequence[tuple[str, str]]]) -> str:
    """An HTML table; each cell is ``(html, css class)``, the HTML already escaped.

    The table sits in a box that scrolls sideways when it is wider than the page.

    Parameters
    ----------
    table_id : str
        The table's ``id``.
    header : sequence of str
        Column titles (escaped here).
    rows : sequence of sequence of (str, str)
        Body rows.

    Returns
    -------
    str
        The ``<table>`` element.
    """
    head = "".join(f"<th>{escape(h)}</th>" for h in header)
    body = "\n".join(
        "<tr>" + "".join(f'<td class="{cls}">{cell}</td>' for cell, cls in row) + "</tr>"
        for row in rows
    )
    return (
        f'<div class="table-scroll"><table id="{escape(table_id)}">\n'
        f"<thead><tr>{head}</tr></thead>\n<tbody>\n{body}\n</tbody>\n</table></div>"
    )


def params(items: Sequence[tuple[str, str]]) -> str:
    """A definition list of ``(name, value)`` pairs (both escaped).

    Parameters
    ----------
    items : sequence of (str, str)
        Names and values.

    Returns
    -------
    str
        The ``<dl class="params">`` element.
    """
    inner = "".join(f"<dt>{escape(k)}</dt><dd>{escape(v)}</dd>" for k, v in items)
    return f'<dl class="params">{inner}</dl>'


def figure_html(figure: Figure) -> str:
    """The ``<figure>`` element of an image, embedded as a base64 data URI.

    Parameters
    ----------
    figure : Figure
        The image and its caption.

    Returns
    -------
    str
        The element.

    Raises
    ------
    ValueError
        For a file type that cannot be embedded.
    """
    path = Path(figure.path)
    mime = _MIME.get(path.suffix.lower())
    if mime is None:
        raise ValueError(
            f"figure {figure.name!r}: cannot embed {path.name}, expected one of {', '.join(_MIME)}"
        )
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    name = escape(figure.name)
    # one image: a click targets the wrapper, which CSS then shows full size above the
    # page; a click anywhere on it follows the close link back to the figure
    return (
        f'<figure id="{name}">\n<div class="zoom" id="view-{name}">'
        f'<a class="open" href="#view-{name}" title="click to enlarge">'
        f'<img alt="{name}" src="data:{mime};base64,{data}"></a>'
        f'<a class="close" href="#{name}" aria-label="close">&times;</a></div>\n'
        f"<figcaption><b>{name}</b>: {escape(figure.caption)}</figcaption>\n</figure>"
    )


def _toc(sections: Sequence[Section]) -> str:
    items = []
    for section in sections:
        inner = [
            f'<li><a href="#{escape(f.name)}">{escape(f.name)}</a></li>' for f in section.figures
        ]
        inner += [
            f'<li><a href="#{escape(p.name)}">{escape(p.title)}</a> (interactive)</li>'
            for p in section.plots
        ]
        sub = f"<ul>{''.join(inner)}</ul>" if inner else ""
        items.append(f'<li><a href="#{escape(section.id)}">{escape(section.title)}</a>{sub}</li>')
    return f'<nav class="toc"><b>Contents</b><ul>{"".join(items)}</ul></nav>'


def write_page(
    path: Path, title: str, sections: Sequence[Section], *, meta: str = "", intro: str = ""
) -> Path:
    """Write one self-contained HTML page (inline CSS, images as data URIs), atomically.

    The page: the title, ``meta``, ``intro``, every section's ``lead``, a table of
    contents (sections, their figures and plots), then the sections. plotly.js is
    inlined once, in the head, if any section has an interactive plot; a page without
    plots has no script at all.

    Parameters
    ----------
    path : pathlib.Path
        Destination HTML file; its folder must exist.
    title : str
        Page title and top heading (escaped).
    sections : sequence of Section
        Rendered in order: heading, body, figures, interactive plots.
    meta : str
        A plain-text line under the title (e.g. the version).
    intro : str
        HTML under it, before the leads (self-contained, escaped by the caller).

    Returns
    -------
    pathlib.Path
        The file written (nothing is written if a figure cannot be embedded).

    Examples
    --------
    >>> write_page(Path("out.html"), "Notes", [Section.from_text("A", ["x < y"])])
    ... # doctest: +SKIP
    """
    # no clock time: two runs with the same inputs write the same page (run.json has it)
    stamp = meta or ""
    plots = [p for section in sections for p in section.plots]
    head = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(title)}</title>",
        f"<style>{CSS}</style>",
    ]
    if plots:
        head.append(plotly_script())
    parts = [
        *head,
        "</head>",
        "<body>",
        f"<h1>{escape(title)}</h1>",
        f'<p class="meta">{escape(stamp)}</p>',
    ]
    if intro:
        parts.append(intro)
    parts += [section.lead for section in sections if section.lead]
    parts.append(_toc(sections))
    for section in sections:
        parts += [f'<h2 id="{escape(section.id)}">{escape(section.title)}</h2>', section.body]
        parts += [figure_html(f) for f in section.figures]
        parts += [p.html() for p in section.plots]
    parts += ["</body>", "</html>", ""]
    return atomic_write_text(path, "\n".join(parts))
