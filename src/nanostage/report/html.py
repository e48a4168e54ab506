"""One self-contained HTML page from the sections it is handed.

:func:`write_page` writes a title, then each :class:`Section` (its heading, its HTML body,
its figures with captions), with the CSS inline and the images as base64 data URIs, so
the page can be mailed or archived as one file. It knows no study: every study renders
its own section (see :mod:`nanostage.studies`); the helpers here (:func:`table`,
:func:`params`, :func:`escape`) are for them.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..io import atomic_write_text

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto;
       max-width: 1100px; padding: 0 1em; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.25em; border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 2em; }
h3 { font-size: 1.05em; margin-top: 1.5em; }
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
    """What a study contributes to the page: a heading, an HTML body and figures.

    Parameters
    ----------
    title : str
        Heading (plain text, escaped).
    body : str
        HTML inserted verbatim; it must be self-contained and escape its own text.
    figures : tuple of Figure
        Shown after the body, in order.
    """

    title: str
    body: str
    figures: tuple[Figure, ...] = ()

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
        f'<table id="{escape(table_id)}">\n<thead><tr>{head}</tr></thead>\n'
        f"<tbody>\n{body}\n</tbody>\n</table>"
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
    return (
        f'<figure id="{name}">\n<img alt="{name}" src="data:{mime};base64,{data}">\n'
        f"<figcaption><b>{name}</b>: {escape(figure.caption)}</figcaption>\n</figure>"
    )


def write_page(path: Path, title: str, sections: Sequence[Section], *, meta: str = "") -> Path:
    """Write one self-contained HTML page (inline CSS, images as data URIs), atomically.

    Parameters
    ----------
    path : pathlib.Path
        Destination HTML file; its folder must exist.
    title : str
        Page title and top heading (escaped).
    sections : sequence of Section
        Rendered in order: heading, body, figures.
    meta : str
        A plain-text line under the title (e.g. the version); the UTC time is appended.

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
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(title)}</title>",
        f"<style>{CSS}</style>",
        "</head>",
        "<body>",
        f"<h1>{escape(title)}</h1>",
        f'<p class="meta">{escape(stamp)}</p>',
    ]
    for section in sections:
        parts += [f"<h2>{escape(section.title)}</h2>", section.body]
        parts += [figure_html(f) for f in section.figures]
    parts += ["</body>", "</html>", ""]
    return atomic_write_text(path, "\n".join(parts))
