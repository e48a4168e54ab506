"""The sweep's interactive plot: every run's NRMSE against each uncertain parameter.

Zoom, pan and hover (run index, parameter value, NRMSE) on the runs of ``runs.parquet``,
one panel per uncertain parameter, one trace per compensator; unstable runs are left out
(the summary table counts them). Drawn by plotly through
:class:`~nanostage.report.interactive.Interactive`.
"""

from __future__ import annotations

from ...report.interactive import Interactive
from .spec import SweepSpec


def runs_plot(spec: SweepSpec, table) -> Interactive | None:
    """NRMSE (log axis) of each stable run against each uncertain parameter.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    table : pyarrow.Table
        ``runs.parquet``'s rows.

    Returns
    -------
    Interactive or None
        The plot; None when the spec has no uncertain parameter or no run is stable.
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    names = [n for n, _ in spec.uncertain]
    rows = [r for r in table.to_pylist() if r["stable"] and r["nrmse_percent"] > 0]
    if not names or not rows:
        return None
    fig = make_subplots(rows=1, cols=len(names), shared_yaxes=True, horizontal_spacing=0.04)
    for col, name in enumerate(names, start=1):
        for comp in spec.compensators:
            mine = [r for r in rows if r["compensator"] == comp]
            fig.add_trace(
                go.Scattergl(
                    x=[r[name] for r in mine],
                    y=[r["nrmse_percent"] for r in mine],
                    customdata=[r["run"] for r in mine],
                    mode="markers",
                    marker={"size": 4},
                    name=comp,
                    legendgroup=comp,
                    showlegend=col == 1,
                    hovertemplate=f"run %{{customdata}}<br>{name} = %{{x:.4g}}"
                    "<br>NRMSE %{y:.4g} %<extra>" + comp + "</extra>",
                ),
                row=1,
                col=col,
            )
        fig.update_xaxes(title_text=name, row=1, col=col)
    fig.update_yaxes(type="log", title_text="NRMSE (%)", row=1, col=1)
    fig.update_layout(
        height=420,
        margin={"l": 60, "r": 10, "t": 30, "b": 50},
        legend={"orientation": "h", "y": 1.02, "yanchor": "bottom", "x": 0},
        template="plotly_white",
    )
    return Interactive(
        "sweep-runs",
        "NRMSE of every run against each uncertain parameter",
        f"{len(rows)} stable runs of {table.num_rows}; one point per run and compensator, "
        "the controller designed on the nominal stage.",
        fig.to_json(),
    )
