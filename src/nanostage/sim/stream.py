"""Long runs in chunks: the trace streamed to a file, metrics and verdicts kept in one pass.

:func:`simulate_to` runs the same compiled loop as :func:`~nanostage.simulate`, a chunk of
control periods at a time with the loop's whole state carried across chunks (bit for bit
the run :func:`~nanostage.simulate` gives), and keeps nothing that grows with the run:
each chunk is written to the trace (every ``q``-th period for a ``trace_rate``), folded into
the metrics and verdicts (:class:`~nanostage.sim.verdicts.RunStats`) and into a min/max
envelope for the plot, then dropped.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import _validate as check
from ..compensators import Compensator
from ..control import PID
from ..stage import Stage
from ..trajectory import Trajectory
from . import _loop
from ._runner import check_duration, check_reference, control_samples, prepare, reference_chunk
from .result import SIGNALS, column_name, verdict_summary
from .verdicts import RunStats, Verdicts

#: control periods per chunk (21 s at 6.25 kHz; about 20 MB of trace and signals)
CHUNK_SAMPLES = 2**17
#: most control periods of one streamed run (44 h at 6.25 kHz)
MAX_STREAM_SAMPLES = 10**9
#: buckets of the plot envelope (each keeps its minimum and maximum)
ENVELOPE_BUCKETS = 2000
#: the signals of the plot envelope
ENVELOPE_SIGNALS = ("reference", "measured_position", "error")


def _signals(trace: np.ndarray, t: np.ndarray) -> dict[str, np.ndarray]:
    y = trace[:, _loop.T_Y]
    return {
        "t": t,
        "reference": trace[:, _loop.T_REF],
        "position": trace[:, _loop.T_X],
        "measured_position": y,
        "error": trace[:, _loop.T_REF] - y,
        "velocity": trace[:, _loop.T_V],
        "current": trace[:, _loop.T_U],
        "friction": trace[:, _loop.T_F],
        "friction_estimate": trace[:, _loop.T_FHAT],
        "innovation": trace[:, _loop.T_INNOV],
        "nis": trace[:, _loop.T_NIS],
    }


class _FileTrace:
    """A CSV or Parquet trace written chunk by chunk to a temporary sibling, renamed at the
    end (a killed run leaves no truncated trace under the final name)."""

    def __init__(self, path: Path) -> None:
        kind = path.suffix.lower()
        if kind not in (".csv", ".parquet"):
            raise ValueError(f"trace must end in .csv or .parquet, got {str(path)!r}")
        if not path.parent.is_dir():
            raise ValueError(f"trace folder {str(path.parent)!r} does not exist")
        self.path = path
        self.kind = kind
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
        os.close(fd)
        self.tmp = Path(tmp)
        self.writer: Any = None
        if kind == ".csv":
            self.handle = open(self.tmp, "w", encoding="utf-8", newline="")
            self.handle.write(",".join(column_name(n, u) for n, u in SIGNALS.items()) + "\n")
        else:
            try:
                import pyarrow as pa
                import pyarrow.parquet as pq
            except ImportError:  # pragma: no cover - depends on the environment
                raise ImportError(
                    "a Parquet trace needs pyarrow: pip install 'nanostage[parquet]'"
                ) from None
            self.pa = pa
            schema = pa.schema([(column_name(n, u), pa.float64()) for n, u in SIGNALS.items()])
            self.writer = pq.ParquetWriter(self.tmp, schema)

    def __call__(self, chunk: dict[str, np.ndarray]) -> None:
        if self.kind == ".csv":
            data = np.column_stack([chunk[n] for n in SIGNALS])
            # what np.savetxt(fmt="%.10g", delimiter=",") writes, in one formatting call
            # for the chunk instead of one per row: a third less time, the same bytes
            row = ",".join(["%.10g"] * data.shape[1]) + "\n"
            self.handle.write((row * data.shape[0]) % tuple(data.ravel().tolist()))
        else:
            names = [column_name(n, u) for n, u in SIGNALS.items()]
            table = self.pa.table(dict(zip(names, (chunk[n] for n in SIGNALS), strict=True)))
            self.writer.write_table(table)

    def close(self, keep: bool) -> None:
        if self.kind == ".csv":
            self.handle.close()
        else:
            self.writer.close()
        if keep:
            os.chmod(self.tmp, 0o666 & ~_umask())
            os.replace(self.tmp, self.path)
        else:
            self.tmp.unlink(missing_ok=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _bucket_extremes(v: np.ndarray, size: int) -> np.ndarray:
    """Per run of ``size`` samples of ``v`` (the last may be shorter), the indices of its
    minimum and maximum (numpy's ``argmin``, ``argmax``: the first of equal values),
    ascending, once when they coincide; runs in order.

    Parameters
    ----------
    v : numpy.ndarray
        The samples, one-dimensional.
    size : int
        Samples per run, >= 1.

    Returns
    -------
    numpy.ndarray
        The indices (int64), ascending.
    """
    full = v.size // size
    rest = v.size - full * size
    parts = []
    for start, body in (
        (0, v[: full * size].reshape(full, size)),
        (full * size, v[full * size :].reshape(1 if rest else 0, rest)),
    ):
        if body.size == 0:
            continue
        lo, hi = body.argmin(axis=1), body.argmax(axis=1)
        base = start + np.arange(body.shape[0]) * body.shape[1]
        pairs = np.column_stack((base + np.minimum(lo, hi), base + np.maximum(lo, hi)))
        # the second of a pair is left out where the minimum is the maximum
        keep = np.column_stack((np.ones(lo.size, dtype=bool), lo != hi))
        parts.append(pairs[keep])
    return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)


class _Envelope:
    """Per bucket of ``size`` periods, the minimum and maximum of each plotted signal."""

    def __init__(self, n: int, period: float) -> None:
        self.size = max(1, math.ceil(n / ENVELOPE_BUCKETS))
        self.period = period
        self.parts: dict[str, list[np.ndarray]] = {s: [] for s in ENVELOPE_SIGNALS}

    def add(self, k0: int, chunk: dict[str, np.ndarray]) -> None:
        # chunks hold whole buckets (their length is a multiple of size), but the last
        for name in ENVELOPE_SIGNALS:
            v = chunk[name]
            idx = _bucket_extremes(v, self.size)
            self.parts[name].append(np.column_stack(((k0 + idx) * self.period, v[idx])))

    def arrays(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        out = {}
        for name, parts in self.parts.items():
            both = np.concatenate(parts) if parts else np.zeros((0, 2))
            out[name] = (both[:, 0].copy(), both[:, 1].copy())
        return out


@dataclass(frozen=True, eq=False)
class StreamedRun:
    """What a streamed run keeps: its metrics, verdicts, status and a plot envelope.

    Parameters
    ----------
    samples : int
        Control periods run (fewer than ``planned_samples`` if the run stopped).
    planned_samples : int
        Control periods asked for.
    control_rate : float
        Control rate (Hz).
    trace : str or None
        The trace file written, or None.
    trace_rate : float or None
        Rate of the written trace (Hz): ``control_rate / trace_every``.
    trace_every : int
        Every how many control periods a trace row was written.
    trace_rows : int
        Rows written to the trace.
    stable : bool
        False if the run diverged or stayed saturated too long.
    reason : str
        Why the run is not stable ("" when it is).
    saturated_fraction : float
        Fraction of control periods at the current limit.
    verdicts : Verdicts
        Metrics (NRMSE, rms, peak) and verdicts (limit cycle, tracking) over
        ``t >= verdicts.start``, from every control period, not only the written ones.
    metadata : dict
        What was run (seed, observer, and what the caller adds).
    envelope : dict
        Signal name (``reference``, ``measured_position``, ``error``) to ``(t, value)``:
        the minimum and maximum of each of about 2000 equal spans, in time order.
    """

    samples: int
    planned_samples: int
    control_rate: float
    trace: str | None
    trace_rate: float | None
    trace_every: int
    trace_rows: int
    stable: bool
    reason: str
    saturated_fraction: float
    verdicts: Verdicts
    metadata: dict[str, Any] = field(default_factory=dict)
    envelope: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict, repr=False)

    @property
    def limit_cycle(self) -> bool:
        """The limit-cycle verdict (see :mod:`nanostage.sim.verdicts`)."""
        return self.verdicts.limit_cycle

    @property
    def tracking(self) -> bool | None:
        """The tracking verdict (see :mod:`nanostage.sim.verdicts`)."""
        return self.verdicts.tracking

    def __repr__(self) -> str:
        v = self.verdicts
        state = "stable" if self.stable else f"unstable ({self.reason})"
        nrmse = "n/a" if v.nrmse_percent is None else f"{v.nrmse_percent:.3g} %"
        return (
            f"StreamedRun({self.samples} periods = {self.samples / self.control_rate:.6g} s, "
            f"{state}, limit_cycle={v.limit_cycle}, tracking={v.tracking}, NRMSE {nrmse} "
            f"from t = {v.start:g} s, trace={self.trace!r} ({self.trace_rows} rows))"
        )

    def summary(self) -> dict[str, Any]:
        """Headline figures in nm and %, as :meth:`SimulationResult.summary` gives them.

        Returns
        -------
        dict
            ``nrmse_percent``, ``rms_error_nm``, ``peak_error_nm``, ``stable``, ``reason``,
            the verdicts, ``saturated_fraction``, ``evaluated_from_s``, the run's size and
            trace, and the metadata.
        """
        v = self.verdicts
        return {
            "nrmse_percent": v.nrmse_percent,
            "rms_error_nm": v.rms_error * 1e9,
            "peak_error_nm": v.peak_error * 1e9,
            "stable": self.stable,
            "reason": self.reason,
            **verdict_summary(v),
            "saturated_fraction": self.saturated_fraction,
            "evaluated_from_s": v.start,
            "samples": self.samples,
            "simulated_s": self.samples / self.control_rate,
            "trace_rate_hz": self.trace_rate,
            "trace_rows": self.trace_rows,
            **self.metadata,
        }

    def plot(self, axes=None):
        """Reference vs position and the tracking error, from the envelope.

        Parameters
        ----------
        axes : sequence of matplotlib.axes.Axes, optional
            Two axes to draw into; a new figure if omitted.

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        from .plot import draw_tracking

        v = self.verdicts
        return draw_tracking(
            self.envelope,
            self.metadata.get("label", ""),
            axes,
            metric_start=v.start,
            nrmse_percent=v.nrmse_percent,
        )


def simulate_to(
    trace: str | os.PathLike | Callable[[dict[str, np.ndarray]], None] | None,
    plant: Stage,
    reference: Trajectory,
    controller: PID,
    compensator: Compensator | None = None,
    seed: int = 0,
    *,
    duration: float | None = None,
    trace_rate: float | None = None,
    metric_start: float = 0.0,
    chunk_samples: int = CHUNK_SAMPLES,
    on_end: Callable[[StreamedRun], None] | None = None,
) -> StreamedRun:
    """Run :func:`~nanostage.simulate` in chunks, streaming the trace; memory stays flat.

    The loop runs ``chunk_samples`` control periods at a time with its whole state (plant,
    delay line, PID, compensator, noise generator) carried over, so the signals are bit for
    bit those of one :func:`~nanostage.simulate` call (tested). Each chunk goes to the
    trace, then to the metrics and verdicts and the plot envelope, and is dropped: a
    one-hour run at 6.25 kHz (22.5 million periods) needs about as much memory as a
    one-minute run (``benchmarks/bench_memory.py``).

    Parameters
    ----------
    trace : str, os.PathLike, callable or None
        Where the signals go: a ``.csv`` (header ``name_unit``, e.g. ``t_s``, the format of
        :meth:`SimulationResult.write_csv`) or ``.parquet`` file, written to a temporary
        sibling and renamed when the run ends; a callable given each chunk as a dict of
        signal name to array (:data:`~nanostage.sim.SIGNALS`); or None for no trace.
    plant, reference, controller, compensator, seed
        As for :func:`~nanostage.simulate`.
    duration : float, optional
        Simulated time (s); ``reference.t[-1]`` if omitted.
    trace_rate : float, optional
        Rate of the written trace (Hz), in (0, control rate]: every ``q``-th control
        period is written, ``q = floor(control_rate / trace_rate)``, exact samples (not
        averages); every period if omitted. The metrics and verdicts always use every
        period.
    metric_start : float
        Start of the window of the metrics and verdicts (s), >= 0.
    chunk_samples : int
        Control periods per chunk, 1 to 2**24.
    on_end : callable, optional
        Called with the result as soon as the loop has ended, before the trace's last
        chunk is written and its file renamed into place (``result.trace`` names it):
        the caller can draw from the envelope while the trace is written (``nanostage
        simulate`` hands it to its figure process). An exception from it discards the
        trace.

    Returns
    -------
    StreamedRun
        Metrics, verdicts, status and the plot envelope.

    Raises
    ------
    ValueError
        If an argument is out of range or the run exceeds :data:`MAX_STREAM_SAMPLES`.

    Examples
    --------
    >>> from nanostage import PID, Stage, sine
    >>> from nanostage.sim import simulate_to
    >>> stage = Stage.default()
    >>> ref = sine(2e-6, 0.5, duration=4.0, rate=100.0)  # .at() is exact between samples
    >>> run = simulate_to(None, stage, ref, PID.for_stage(stage), metric_start=2.0)
    >>> run.samples, run.stable, run.limit_cycle, run.tracking
    (24938, True, False, True)
    """
    if not isinstance(plant, Stage):
        raise ValueError(f"plant must be a nanostage.Stage, got {type(plant).__name__}")
    check_reference(reference)
    duration = check_duration(duration)
    metric_start = check.nonnegative("metric_start", metric_start, "s")
    chunk_samples = check.integer("chunk_samples", chunk_samples, 1, 2**24)
    cr = plant.control_rate
    every = 1
    if trace_rate is not None:
        trace_rate = check.in_range("trace_rate", trace_rate, 0.0, cr, "Hz", low_open=True)
        every = max(1, math.floor(cr / trace_rate * (1 + 1e-12)))
    n = control_samples(reference, cr, duration)
    if n > MAX_STREAM_SAMPLES:
        raise ValueError(
            f"a run of {n} control periods ({n / cr:.6g} s at {cr:g} Hz) exceeds the limit "
            f"of {MAX_STREAM_SAMPLES:.0e}: shorten duration or the reference"
        )
    sink: Callable[[dict[str, np.ndarray]], None] | None
    if trace is None or callable(trace):
        sink, file_trace = trace, None
    else:
        file_trace = _FileTrace(Path(os.fspath(trace)))
        sink = file_trace
    try:
        result, last = _stream(
            sink,
            plant,
            reference,
            controller,
            compensator,
            seed,
            n,
            every,
            metric_start,
            chunk_samples,
        )
        run = StreamedRun(
            **result,
            control_rate=cr,
            trace=None if file_trace is None else str(file_trace.path),
            trace_rate=None if trace is None else cr / every,
            trace_every=every,
        )
        if on_end is not None:
            on_end(run)
        if sink is not None and last is not None:
            sink(last)
    except BaseException:
        if file_trace is not None:
            file_trace.close(keep=False)
        raise
    if file_trace is not None:
        file_trace.close(keep=True)
    return run


def _stream(sink, plant, reference, controller, compensator, seed, n, every, start, chunk):
    cr = plant.control_rate
    envelope = _Envelope(n, plant.control_period)
    # whole envelope buckets per chunk, so no bucket straddles two chunks
    chunk = envelope.size * max(1, chunk // envelope.size)
    # first pass: the reference's range over the run (the runaway limit and the
    # verdicts' threshold depend on it), chunk by chunk
    lo, hi, ref0 = math.inf, -math.inf, 0.0
    for k0 in range(0, n, chunk):
        r = reference_chunk(reference, cr, k0, min(n, k0 + chunk))
        if k0 == 0:
            ref0 = float(r[0])
        lo, hi = min(lo, float(r.min())), max(hi, float(r.max()))
    run = prepare(plant, reference, controller, compensator, seed, n, ref0, hi - lo)
    stats = RunStats(start, n, run.period, run.threshold)
    rows = 0
    # the trace rows of the last chunk, written by the caller after the run's result
    last = None
    for k0 in range(0, n, chunk):
        ref = reference_chunk(reference, cr, k0, min(n, k0 + chunk))
        trace = run.step(ref)
        signals = _signals(trace, np.arange(k0, k0 + trace.shape[0]) * run.period)
        if sink is not None:
            first = (-k0) % every
            picked = {name: s[first::every] for name, s in signals.items()}
            rows += picked["t"].size
            if run.finished or k0 + chunk >= n:
                last = picked
            else:
                sink(picked)
        stats.add(k0, signals["reference"], signals["measured_position"])
        envelope.add(k0, signals)
        if run.finished:
            break
    return {
        "samples": run.done,
        "planned_samples": n,
        "trace_rows": rows,
        "stable": run.stable,
        "reason": run.reason(),
        "saturated_fraction": run.saturated / max(run.done, 1),
        "verdicts": stats.result(),
        "metadata": run.metadata(),
        "envelope": envelope.arrays(),
    }, last
