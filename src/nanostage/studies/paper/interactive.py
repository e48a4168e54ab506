"""The paper study's interactive traces: the kept runs, zoomable, beside the static figures.

Drawing only, from the runs the study kept (the 0.5 Hz / 2000 nm sine with and without
the observer, the linear move with each controller); nothing is simulated.
"""

from __future__ import annotations

from ...report.interactive import Interactive, scope
from ..controllers import Controller
from .figures import _LABELS, NM, _kept, _linear_reference
from .runs import StudyView, linear_move, metric_start

MM = 1e3  # m -> mm


def interactive_traces(rep: StudyView) -> list[Interactive]:
    """Zoomable tracking traces of the headline sine and of the linear move.

    Parameters
    ----------
    rep : StudyView
        The study; its kept runs are drawn.

    Returns
    -------
    list of Interactive
        The sine (position and error, PID alone and with the observer) and the linear
        move (reference velocity and each controller's error); empty if the study kept
        no runs.
    """
    try:
        sines = {c: _kept(rep, "sine", c) for c in (Controller.PID, Controller.PID_KF)}
        linear = {c: _kept(rep, "linear", c) for c in Controller}
    except KeyError:
        return []
    first = next(iter(sines.values()))
    position = [("reference", first.result.t, first.result.reference * NM)]
    position += [
        (f"position, {_LABELS[c]}", o.result.t, o.result.measured_position * NM)
        for c, o in sines.items()
    ]
    error = [(f"error, {_LABELS[c]}", o.result.t, o.result.error * NM) for c, o in sines.items()]
    spec = first.spec
    sine_plot = scope(
        "trace_sine",
        f"Sine {spec.frequency_hz:g} Hz / {spec.amplitude_m * NM:g} nm (Figs. 4-5)",
        "Reference and measured position, and the tracking error, with the PID alone and "
        "with the observer (constant R); the shaded start-up is left out of the metrics.",
        [("position (nm)", position), ("error (nm)", error)],
        shade_until=metric_start(spec),
    )
    traj = linear_move(rep.stage.control_rate)
    lin_first = next(iter(linear.values()))
    velocity = _linear_reference(traj, lin_first.result)
    linear_plot = scope(
        "trace_linear",
        "Linear move (Figs. 8-10)",
        "Reference velocity and the tracking error of each controller on the 10 mm move "
        "with return.",
        [
            ("ref. velocity (mm/s)", [("reference velocity", lin_first.result.t, velocity * MM)]),
            (
                "error (nm)",
                [(_LABELS[c], o.result.t, o.result.error * NM) for c, o in linear.items()],
            ),
        ],
    )
    return [sine_plot, linear_plot]
