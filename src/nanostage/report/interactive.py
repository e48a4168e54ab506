"""Interactive plots for the HTML report: zoom, pan and hover, drawn by plotly.

A :class:`Interactive` holds a plotly figure as JSON and renders itself as a ``<figure>``
whose script draws it; :func:`~nanostage.report.html.write_page` inlines plotly.js once
per page (:func:`plotly_script`), so the report stays one offline file. :func:`scope`
builds the usual one: panels of time series over a shared time axis, like a Simulink
scope. Long traces are thinned by :func:`nanostage.sim.plot.envelope` (the minimum and
maximum of equal spans, so every peak survives) and the caption says by how much. The
static PNGs stay what the docs quote.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..sim.plot import envelope

#: most points per interactive trace (min/max of half as many spans)
MAX_POINTS = 6000


@dataclass(frozen=True)
class Interactive:
    """A plotly figure on the page.

    Parameters
    ----------
    name : str
        Its ``id`` on the page.
    title : str
        Short title (the table of contents shows it).
    caption : str
        Plain text under the plot (escaped).
    spec : str
        The figure as plotly JSON (``{"data": ..., "layout": ...}``).
    """

    name: str
    title: str
    caption: str
    spec: str

    def html(self) -> str:
        """The ``<figure>`` with the plot's ``<div>`` and the script that draws it.

        Returns
        -------
        str
            HTML; needs plotly.js on the page (:func:`plotly_script`).
        """
        from html import escape

        name = escape(self.name, quote=True)
        # inside <script>, "</" would end the element early
        spec = self.spec.replace("</", "<\\/")
        return (
            f'<figure id="{name}">\n<div class="plot" id="plot-{name}"></div>\n'
            f"<script>(function(){{var s={spec};"
            f'Plotly.newPlot("plot-{name}",s.data,s.layout,'
            "{responsive:true,displaylogo:false,scrollZoom:true});})();</script>\n"
            f"<figcaption><b>{escape(self.title)}</b> (interactive: drag to zoom, "
            f"double-click to reset, hover for values): {escape(self.caption)}</figcaption>\n"
            "</figure>"
        )


def plotly_script() -> str:
    """plotly.js inline, as one ``<script>`` element (about 4.8 MB).

    Returns
    -------
    str
        The element.
    """
    from plotly.offline import get_plotlyjs

    return f"<script>{get_plotlyjs()}</script>"


Trace = tuple[str, np.ndarray, np.ndarray]


def scope(
    name: str,
    title: str,
    caption: str,
    panels: Sequence[tuple[str, Sequence[Trace]]],
    *,
    max_points: int = MAX_POINTS,
    shade_until: float = 0.0,
) -> Interactive:
    """Panels of time series over one shared, zoomable time axis.

    Parameters
    ----------
    name : str
        The plot's ``id`` on the page.
    title : str
        Short title.
    caption : str
        What is shown; the thinning is appended.
    panels : sequence of (str, sequence of (str, ndarray, ndarray))
        Per panel, top to bottom: its y-axis label and its traces ``(label, t, y)``.
    max_points : int
        Most points per trace (min/max thinning, :func:`~nanostage.sim.plot.envelope`).
    shade_until : float
        Shade ``t < shade_until`` (s), e.g. a start-up the metrics leave out; 0 for none.

    Returns
    -------
    Interactive
        The plot.
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    fig = make_subplots(rows=len(panels), cols=1, shared_xaxes=True, vertical_spacing=0.06)
    shown = total = 0
    for row, (ylabel, traces) in enumerate(panels, start=1):
        for label, t, y in traces:
            tt, yy = envelope(np.asarray(t, float), np.asarray(y, float), max_points)
            shown = max(shown, tt.size)
            total = max(total, np.asarray(t).size)
            fig.add_trace(
                go.Scatter(
                    x=tt.astype(np.float32),
                    y=yy.astype(np.float32),
                    name=label,
                    mode="lines",
                    line={"width": 1},
                    legendgroup=str(row),
                ),
                row=row,
                col=1,
            )
        fig.update_yaxes(title_text=ylabel, row=row, col=1)
        if shade_until > 0:
            fig.add_vrect(
                x0=0, x1=shade_until, fillcolor="#888", opacity=0.15, line_width=0, row=row, col=1
            )
    fig.update_xaxes(title_text="time (s)", row=len(panels), col=1)
    fig.update_layout(
        height=260 * len(panels) + 80,
        margin={"l": 60, "r": 10, "t": 30, "b": 40},
        hovermode="x unified",
        legend={"orientation": "h", "y": 1.02, "yanchor": "bottom", "x": 0},
        template="plotly_white",
    )
    thinning = (
        f" Each trace shows {shown} of its {total} samples (the minimum and maximum of "
        "equal spans, so every peak is kept)."
        if shown < total
        else ""
    )
    return Interactive(name, title, caption + thinning, fig.to_json())
