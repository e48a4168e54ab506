"""Figures of a loop analysis (plotting only: every curve is a response the analysis
computed; nothing is evaluated here).

Bode of ``L``, ``|S|`` and ``|T|``, the Nyquist curve of ``L`` around -1, and ``|PS|`` of
every loop in one plot, drawn with :mod:`nanostage.report.plotting` (pyplot-free figures,
atomic PNGs).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Protocol

import numpy as np

from ..parallel import submit_map
from ..report.plotting import new_figure, save_png


class LoopView(Protocol):
    """What the figures read from a :class:`~nanostage.analysis.LoopAnalysis`."""

    label: str
    frequency_hz: np.ndarray
    loop_gain: np.ndarray
    sensitivity: np.ndarray
    complementary: np.ndarray
    process_sensitivity: np.ndarray
    crossover_hz: float
    stable: bool


def _color(i: int, n: int):
    """Colour of the ``i``-th of ``n`` loops: matplotlib's default cycle, ``tab20`` when
    there are more loops than it has colours (``nanostage analyze --compensator all``)."""
    if n <= 10:
        return f"C{i}"
    import matplotlib

    return matplotlib.colormaps["tab20"](i % 20)


def _db(h: np.ndarray) -> np.ndarray:
    return 20 * np.log10(np.abs(h))


def _name(loop: LoopView) -> str:
    return loop.label if loop.stable else f"{loop.label} (UNSTABLE)"


def plot_bode(loops: Sequence[LoopView]):
    """Magnitude (dB) and phase (degrees) of the loop gain ``L`` of each loop.

    Parameters
    ----------
    loops : sequence of LoopAnalysis
        The loops, drawn in order.

    Returns
    -------
    matplotlib.figure.Figure
        Two stacked axes.
    """
    fig, axes = new_figure((7.5, 6.0), 2, 1, sharex=True)
    mag, phase = axes[0, 0], axes[1, 0]
    for i, loop in enumerate(loops):
        color = _color(i, len(loops))
        mag.semilogx(loop.frequency_hz, _db(loop.loop_gain), color=color, label=_name(loop))
        unwrapped = np.degrees(np.unwrap(np.angle(loop.loop_gain)))
        # the branch where the low-frequency phase is in [-360, 0): a PID on a mass line
        # starts at -270 degrees, not +90
        unwrapped -= 360.0 * np.ceil(unwrapped[0] / 360.0)
        phase.semilogx(loop.frequency_hz, unwrapped, color=color)
    mag.axhline(0.0, color="0.5", lw=0.8)
    for k in range(-3, 1):
        phase.axhline(-180.0 + 360.0 * k, color="0.5", lw=0.8, ls=":")
    mag.set_ylabel("|L| (dB)")
    phase.set_ylabel("phase of L (deg)")
    phase.set_xlabel("frequency (Hz)")
    mag.set_title("loop gain L (broken at the plant input)")
    mag.set_ylim(-80, 100)
    mag.legend(fontsize=8)
    for ax in (mag, phase):
        ax.grid(alpha=0.3, which="both")
    return fig


def plot_sensitivities(loops: Sequence[LoopView]):
    """``|S|`` and ``|T|`` (dB) of each loop, with the 6 dB line (``|S| = 2``).

    Parameters
    ----------
    loops : sequence of LoopAnalysis
        The loops.

    Returns
    -------
    matplotlib.figure.Figure
        One axes.
    """
    fig, axes = new_figure((7.5, 4.5), 1, 1)
    ax = axes[0, 0]
    for i, loop in enumerate(loops):
        f = loop.frequency_hz
        ax.semilogx(
            f, _db(loop.sensitivity), color=_color(i, len(loops)), label=f"|S| {_name(loop)}"
        )
        ax.semilogx(
            f,
            _db(loop.complementary),
            color=_color(i, len(loops)),
            ls="--",
            label=f"|T| {loop.label}",
        )
    ax.axhline(20 * np.log10(2.0), color="C3", lw=0.8, ls=":", label="6 dB (|S| = 2)")
    ax.set_ylim(-60, 20)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("magnitude (dB)")
    ax.set_title("sensitivity S and complementary sensitivity T")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=2)
    return fig


def plot_nyquist(loops: Sequence[LoopView], radius: float = 3.0):
    """The Nyquist curve ``L(e^{j w T})`` of each loop (positive and mirrored negative
    frequencies) around the critical point -1, with the unit circle and the circle
    ``|1 + L| = 1/2`` (outside it ``|S| < 2``).

    Parameters
    ----------
    loops : sequence of LoopAnalysis
        The loops.
    radius : float
        Half-width of the window around the origin.

    Returns
    -------
    matplotlib.figure.Figure
        One axes.
    """
    fig, axes = new_figure((6.0, 6.0), 1, 1)
    ax = axes[0, 0]
    phi = np.linspace(0, 2 * np.pi, 361)
    ax.plot(np.cos(phi), np.sin(phi), color="0.6", lw=0.8, label="|L| = 1")
    ax.plot(-1 + 0.5 * np.cos(phi), 0.5 * np.sin(phi), color="C3", lw=0.8, ls=":", label="|S| = 2")
    for i, loop in enumerate(loops):
        L = loop.loop_gain
        ax.plot(L.real, L.imag, color=_color(i, len(loops)), label=_name(loop))
        ax.plot(L.real, -L.imag, color=_color(i, len(loops)), ls="--", lw=0.8)
    ax.plot([-1], [0], "k+", ms=10)
    ax.set_xlim(-radius, radius)
    ax.set_ylim(-radius, radius)
    ax.set_aspect("equal")
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.set_title("Nyquist of L (dashed: negative frequencies)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return fig


def plot_process_sensitivity(loops: Sequence[LoopView]):
    """``|PS|``, force disturbance at the driven body to measured position (m/N), of every
    loop in one plot: what the friction observer buys against friction.

    Parameters
    ----------
    loops : sequence of LoopAnalysis
        The loops (the PID alone and with the observer).

    Returns
    -------
    matplotlib.figure.Figure
        One axes.
    """
    fig, axes = new_figure((7.5, 4.5), 1, 1)
    ax = axes[0, 0]
    for i, loop in enumerate(loops):
        ax.loglog(
            loop.frequency_hz,
            np.abs(loop.process_sensitivity),
            color=_color(i, len(loops)),
            label=_name(loop),
        )
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|PS| (m/N)")
    ax.set_title("process sensitivity: force disturbance to measured position")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return fig


#: the figures :func:`save_figures` writes: file stem, function, caption
FIGURES = (
    ("bode", plot_bode, "Bode diagram of the loop gain L, broken at the plant input."),
    (
        "sensitivity",
        plot_sensitivities,
        "|S| (solid) and |T| (dashed) of each loop; dotted: 6 dB, the bound tune keeps.",
    ),
    ("nyquist", plot_nyquist, "Nyquist curve of L around -1; outside the dotted circle |S| < 2."),
    (
        "process_sensitivity",
        plot_process_sensitivity,
        "|PS|: a force at the driven body (friction, ripple) to the measured position, with "
        "and without the observer.",
    ),
)


def save_figures(loops: Sequence[LoopView], out: Path) -> list[tuple[str, Path, str]]:
    """Write every figure of :data:`FIGURES` as ``out/analysis_<stem>.png``.

    Parameters
    ----------
    loops : sequence of LoopAnalysis
        The loops.
    out : pathlib.Path
        Existing folder.

    Returns
    -------
    list of tuple
        ``(stem, path, caption)`` per figure.
    """
    written = []
    for stem, plot, caption in FIGURES:
        path = save_png(plot(loops), Path(out) / f"analysis_{stem}.png")
        written.append((stem, path, caption))
    return written


@dataclass(frozen=True)
class LoopCurves:
    """What the figures read from a loop, and nothing else: a
    :class:`~nanostage.analysis.LoopAnalysis` without its python-control systems, which
    do not pickle, so that other processes can draw it (:func:`start_figures`).

    Parameters
    ----------
    label : str
        The loop's name.
    frequency_hz, loop_gain, sensitivity, complementary, process_sensitivity : numpy.ndarray
        The frequency grid and the responses on it, as :class:`LoopView`.
    crossover_hz : float
        Gain crossover (Hz).
    stable : bool
        Whether the closed loop is stable.
    """

    label: str
    frequency_hz: np.ndarray
    loop_gain: np.ndarray
    sensitivity: np.ndarray
    complementary: np.ndarray
    process_sensitivity: np.ndarray
    crossover_hz: float
    stable: bool

    @classmethod
    def of(cls, loop: LoopView) -> LoopCurves:
        """The curves of ``loop`` (the same arrays, not copies).

        Parameters
        ----------
        loop : LoopView
            An analysed loop.

        Returns
        -------
        LoopCurves
            Its fields that :data:`FIGURES` draw.
        """
        return cls(**{f.name: getattr(loop, f.name) for f in fields(cls)})


def start_figures(
    loops: Sequence[LoopView], out: Path, executor: Executor
) -> tuple[list[tuple[str, Path, str]], Callable[[], None]]:
    """:func:`save_figures` drawn on ``executor`` (a local process pool): this returns
    at once.

    Parameters
    ----------
    loops : sequence of LoopAnalysis
        The loops (their :class:`LoopCurves` go to the pool).
    out : pathlib.Path
        Existing folder.
    executor : concurrent.futures.Executor
        Where the figures are drawn.

    Returns
    -------
    written : list of tuple
        What :func:`save_figures` returns, the files there once ``wait()`` returned.
    wait : callable
        Waits for the figures (raises a drawing's error).
    """
    curves = tuple(LoopCurves.of(loop) for loop in loops)
    written = [(stem, Path(out) / f"analysis_{stem}.png", caption) for stem, _, caption in FIGURES]
    jobs = [(i, curves, path) for i, (_, path, _) in enumerate(written)]
    pending = submit_map(_draw, jobs, executor)

    def wait() -> None:
        pending.results()

    return written, wait


def _draw(job: tuple[int, Sequence[LoopView], Path]) -> Path:
    index, loops, path = job
    return save_png(FIGURES[index][1](loops), path)
