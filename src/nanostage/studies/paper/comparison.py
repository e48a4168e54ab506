"""The study against the founding paper: :func:`comparison_rows` and its verdict rules.

:func:`comparison_rows` sets the study's figures beside the founding paper's
(:data:`~nanostage.studies.paper.data.PAPER_RESULTS`) and judges each with an explicit
rule.

Verdict rules (each result gets ``"reproduced"``, ``"partly"`` or ``"not reproduced"``;
``"not evaluated"`` when the data for it is missing or the key is unknown):

- **A number** (an NRMSE, a ratio, an error amplitude): ``"reproduced"`` if ours lies
  within a factor :data:`VALUE_FACTOR` (1.5) of the paper's, ``"partly"`` within
  :data:`PARTLY_FACTOR` (3), else ``"not reproduced"``; a non-finite value (an unstable
  run) is ``"not reproduced"``.
- **A claim checked case by case** (per frequency or per amplitude, or per grid point):
  ``"reproduced"`` if it holds in every case, ``"partly"`` if in at least half of
  them, else ``"not reproduced"`` (:func:`share_verdict`).
- ``sine_error_amplitude_ratio``: the number rule on the ratio of peak errors, PID / PID +
  observer, at 0.5 Hz / 2000 nm. The paper's "about 10x" is the error amplitude of
  Figs. 4-5, the headline sine only (it differs from the 15x NRMSE ratio of the same run);
  the headline NRMSE ratio and the peak ratios over the grid are reported beside it.
- ``linear_pid_peak``: two parts, (a) the PID's peak error on the linear move within
  :data:`VALUE_FACTOR` of the paper's "almost 2000 nm" (Fig. 8), (b) the peak lies within
  :data:`REVERSAL_WINDOW_S` (0.5 s) of a start or stop of the motion ("at the motion
  reversals"). Both: ``"reproduced"``; one: ``"partly"``; none: ``"not reproduced"``.
- ``trend_pid_amplitude`` and ``trend_kf_amplitude`` (Figs. 6 and 7): the cases are the
  frequencies; one holds when the NRMSE (PID alone, or with the observer) falls strictly
  with the amplitude.
- ``trend_pid_frequency``: the cases are the amplitudes; one holds when the max / min of
  the PID NRMSE over the frequencies is below :data:`FLAT_RATIO` (1.3).
- ``trend_kf_frequency``: ``"reproduced"`` if at every amplitude the observer's NRMSE
  rises strictly with the frequency and by at most :data:`SLIGHT_RATIO` (2x) from the
  lowest to the highest; ``"partly"`` if it rises (by any amount) at at least half of the
  amplitudes; else ``"not reproduced"``.
- ``constant_r_oscillation``: two parts, (a) the peak error of the linear move with a
  constant R within :data:`VALUE_FACTOR` of the paper's 6000 nm, (b) the velocity-scaled R
  cures it: its peak error at most :data:`CURE_RATIO` (0.5) times the constant-R one.
  Both: ``"reproduced"``; one: ``"partly"``; none: ``"not reproduced"``.

The thresholds are choices of nanostage, made before looking at the results; they are
module constants so a reader can see and change them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..controllers import Controller
from .data import PAPER_RESULTS, PaperResult
from .runs import StudyView

#: a number is reproduced within this factor of the paper's, either way
VALUE_FACTOR = 1.5
#: ... and partly reproduced within this one
PARTLY_FACTOR = 3.0
#: "barely depends on the frequency": max / min over the frequencies below this
FLAT_RATIO = 1.3
#: "rises slightly": from the lowest to the highest frequency by at most this factor
SLIGHT_RATIO = 2.0
#: "cured by scaling R": adaptive-R peak error at most this fraction of the constant-R one
CURE_RATIO = 0.5
#: a peak error "at the motion reversals": within this time of a start or stop (s)
REVERSAL_WINDOW_S = 0.5
#: the sine of Figs. 4 and 5
HEADLINE_FREQUENCY_HZ = 0.5
HEADLINE_AMPLITUDE_NM = 2000.0

REPRODUCED = "reproduced"
PARTLY = "partly"
NOT_REPRODUCED = "not reproduced"
NOT_EVALUATED = "not evaluated"

#: keys of every row of :func:`comparison_rows`
ROW_KEYS = (
    "key",
    "description",
    "source",
    "unit",
    "paper",
    "paper_text",
    "ours",
    "ours_text",
    "verdict",
    "rule",
)


# -- verdict rules -----------------------------------------------------------------------
def value_verdict(ours: float | None, paper: float) -> str:
    """Judge a number against the paper's by the factor rule.

    Parameters
    ----------
    ours : float or None
        Our value (None: not available).
    paper : float
        The paper's value, > 0.

    Returns
    -------
    str
        ``"reproduced"`` if ``max(ours / paper, paper / ours) <= VALUE_FACTOR``,
        ``"partly"`` if ``<= PARTLY_FACTOR``, ``"not reproduced"`` otherwise (also for a
        non-finite or non-positive value), ``"not evaluated"`` for None.

    Examples
    --------
    >>> value_verdict(16.2, 15.0), value_verdict(0.59, 8.42)
    ('reproduced', 'not reproduced')
    """
    if ours is None:
        return NOT_EVALUATED
    if not (math.isfinite(ours) and ours > 0 and paper > 0):
        return NOT_REPRODUCED
    factor = max(ours / paper, paper / ours)
    if factor <= VALUE_FACTOR:
        return REPRODUCED
    if factor <= PARTLY_FACTOR:
        return PARTLY
    return NOT_REPRODUCED


def share_verdict(n_holding: int, n_cases: int) -> str:
    """Judge a claim checked case by case.

    Parameters
    ----------
    n_holding : int
        Cases in which the claim holds.
    n_cases : int
        Cases checked.

    Returns
    -------
    str
        ``"reproduced"`` if it holds in every case, ``"partly"`` in at least half,
        ``"not reproduced"`` otherwise, ``"not evaluated"`` with no case.

    Examples
    --------
    >>> share_verdict(3, 3), share_verdict(2, 4), share_verdict(1, 4)
    ('reproduced', 'partly', 'not reproduced')
    """
    if n_cases <= 0:
        return NOT_EVALUATED
    if n_holding >= n_cases:
        return REPRODUCED
    if 2 * n_holding >= n_cases:
        return PARTLY
    return NOT_REPRODUCED


# -- data access -------------------------------------------------------------------------
def _grid(
    sine_rows: Sequence[dict], controller: str, column: str = "nrmse_percent"
) -> dict[tuple[float, float], float]:
    """(frequency Hz, amplitude nm) -> ``column`` (NRMSE % by default) of one controller."""
    return {
        (float(r["frequency_hz"]), float(r["amplitude_nm"])): float(r[column])
        for r in sine_rows
        if r["controller"] == controller
    }


def _lookup(grid: dict[tuple[float, float], float], f: float, a: float) -> float | None:
    for (gf, ga), value in grid.items():
        if np.isclose(gf, f) and np.isclose(ga, a):
            return value
    return None


def _series(grid, fixed: float, by: str) -> tuple[list[float], list[float]]:
    """Values along amplitude (``by="amplitude"``, frequency fixed) or along frequency."""
    if by == "amplitude":
        pts = sorted((a, v) for (f, a), v in grid.items() if np.isclose(f, fixed))
    else:
        pts = sorted((f, v) for (f, a), v in grid.items() if np.isclose(a, fixed))
    return [p[0] for p in pts], [p[1] for p in pts]


def _ratio(num: float | None, den: float | None) -> float | None:
    if num is None or den is None:
        return None
    if den == 0:
        return math.inf
    return num / den


def _finite(x: float | None) -> float | None:
    """JSON-safe: NaN and inf become None."""
    return x if x is not None and math.isfinite(x) else None


def _fmt(x: float | None, digits: int = 3) -> str:
    if x is None:
        return "n/a"
    if not math.isfinite(x):
        return str(x)
    return f"{x:.{digits}g}"


def _fold_range(values: Sequence[float]) -> str:
    """``lo-hi`` (one number if they agree within 5 %); non-finite values flagged."""
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return "n/a"
    lo, hi = min(finite), max(finite)
    text = f"{lo:.2g}" if np.isclose(lo, hi, rtol=0.05) else f"{lo:.2g}-{hi:.2g}"
    return text if len(finite) == len(values) else text + " (some non-finite)"


def _with_unit(text: str, unit: str) -> str:
    # a factor reads "15x", other units take a space: "8.42 %", "6000 nm"
    if not unit:
        return text
    return f"{text}{unit}" if unit == "x" else f"{text} {unit}"


# -- the rows ----------------------------------------------------------------------------
def _row(result: PaperResult, ours: float | None, ours_text: str, verdict: str, rule: str):
    paper_text = "yes" if result.value is None else _with_unit(f"{result.value:g}", result.unit)
    return {
        "key": result.key,
        "description": result.description,
        "source": result.source,
        "unit": result.unit,
        "paper": result.value,
        "paper_text": paper_text,
        "ours": _finite(ours),
        "ours_text": ours_text,
        "verdict": verdict,
        "rule": rule,
    }


def _value_row(result: PaperResult, ours: float | None, what: str) -> dict[str, Any]:
    text = "n/a" if ours is None else _with_unit(_fmt(ours), result.unit)
    rule = (
        f"{what}; reproduced within {VALUE_FACTOR:g}x of the paper's, "
        f"partly within {PARTLY_FACTOR:g}x"
    )
    return _row(result, ours, text, value_verdict(ours, result.value), rule)


def _grid_ratios(pid, kf) -> list[float]:
    out = []
    for (f, a), v in sorted(pid.items()):
        r = _ratio(v, _lookup(kf, f, a))
        if r is not None:
            out.append(r)
    return out


def _gmean(values: Sequence[float]) -> float:
    ok = all(math.isfinite(v) and v > 0 for v in values)
    return float(np.exp(np.mean(np.log(values)))) if values and ok else math.nan


def _amplitude_ratio_row(result: PaperResult, sine_rows: Sequence[dict]) -> dict[str, Any]:
    # the paper's "error amplitude" (Figs. 4-5) is the peak of the error, not its RMS:
    # its 10x differs from the 15x NRMSE ratio of the same run
    f0, a0 = HEADLINE_FREQUENCY_HZ, HEADLINE_AMPLITUDE_NM
    peak_pid = _grid(sine_rows, Controller.PID, "peak_error_nm")
    peak_kf = _grid(sine_rows, Controller.PID_KF, "peak_error_nm")
    head = _ratio(_lookup(peak_pid, f0, a0), _lookup(peak_kf, f0, a0))
    rule = (
        f"peak error (PID) / peak error (PID + observer) over the metric window at {f0:g} Hz / "
        f"{a0:g} nm; reproduced within {VALUE_FACTOR:g}x of the paper's, partly within "
        f"{PARTLY_FACTOR:g}x"
    )
    if head is None:
        return _row(result, None, "n/a", NOT_EVALUATED, rule)
    nrmse = _ratio(
        _lookup(_grid(sine_rows, Controller.PID), f0, a0),
        _lookup(_grid(sine_rows, Controller.PID_KF), f0, a0),
    )
    text = f"peak-error ratio {_fmt(head, 3)}x; NRMSE ratio {_fmt(nrmse, 3)}x"
    grid = _grid_ratios(peak_pid, peak_kf)
    if len(grid) > 1:
        text += f"; peak-error ratio over the grid {_fold_range(grid)}x"
    return _row(result, head, text, value_verdict(head, result.value), rule)


def _linear_peak_row(result: PaperResult, linear: dict[str, dict]) -> dict[str, Any]:
    rule = (
        f"(a) peak error of the linear move, PID alone, within {VALUE_FACTOR:g}x of the "
        f"paper's; (b) the peak within {REVERSAL_WINDOW_S:g} s of a start or stop of the "
        "motion; both: reproduced, one: partly"
    )
    pid = linear.get(Controller.PID)
    if pid is None:
        return _row(result, None, "n/a", NOT_EVALUATED, rule)
    peak = float(pid["peak_error_nm"])
    to_edge = float(pid.get("peak_to_reversal_s", math.nan))
    a_ok = value_verdict(peak, result.value) == REPRODUCED
    b_ok = math.isfinite(to_edge) and to_edge <= REVERSAL_WINDOW_S
    text = f"peak error {_fmt(peak)} nm, {_fmt(to_edge, 2)} s from a start or stop of the motion"
    return _row(result, peak, text, share_verdict(int(a_ok) + int(b_ok), 2), rule)


def _trend_amplitude(result: PaperResult, grid, who: str = "PID") -> dict[str, Any]:
    freqs = sorted({f for f, _ in grid})
    falling = []
    for f in freqs:
        _, v = _series(grid, f, "amplitude")
        falling.append(len(v) > 1 and bool(np.all(np.diff(v) < 0)))
    n = sum(falling)
    rule = (
        f"per frequency: NRMSE ({who}) strictly decreasing with the amplitude; "
        "all frequencies: reproduced, at least half: partly"
    )
    if not freqs:
        return _row(result, None, "n/a", NOT_EVALUATED, rule)
    if n == len(freqs):
        text = f"yes, at every frequency ({n}/{len(freqs)})"
    else:
        bad = ", ".join(f"{f:g} Hz" for f, ok in zip(freqs, falling, strict=True) if not ok)
        text = f"no, not monotone at {bad} ({n}/{len(freqs)} frequencies fall)"
    return _row(result, None, text, share_verdict(n, len(freqs)), rule)


def _spread(grid, amplitude: float) -> tuple[float, bool]:
    """max / min over the frequencies at one amplitude, and whether it rises strictly."""
    _, v = _series(grid, amplitude, "frequency")
    arr = np.asarray(v, dtype=float)
    if arr.size < 2 or not np.all(np.isfinite(arr)) or arr.min() <= 0:
        return math.nan, False
    return float(arr.max() / arr.min()), bool(np.all(np.diff(arr) > 0))


def _trend_pid_frequency(result: PaperResult, pid) -> dict[str, Any]:
    amps = sorted({a for _, a in pid})
    spreads = [_spread(pid, a) for a in amps]
    flat = [math.isfinite(s) and s < FLAT_RATIO for s, _ in spreads]
    n = sum(flat)
    rule = (
        f"per amplitude: max / min of the PID NRMSE over the frequencies < {FLAT_RATIO:g}; "
        "all amplitudes: reproduced, at least half: partly"
    )
    if not amps:
        return _row(result, None, "n/a", NOT_EVALUATED, rule)
    worst = max((s for s, _ in spreads if math.isfinite(s)), default=math.nan)
    if n == len(amps):
        text = f"yes (max / min at most {worst:.2f}x)"
    else:
        off = [(s, rises) for (s, rises), ok in zip(spreads, flat, strict=True) if not ok]
        sizes = [s for s, _ in off if math.isfinite(s)]
        verb = "grows" if all(rises for _, rises in off) else "varies"
        if sizes:
            text = f"no, {verb} {_fold_range(sizes)}-fold over the frequencies"
        else:
            text = "no (non-finite or missing NRMSE)"
        if n:
            text += f" ({n}/{len(amps)} amplitudes flat)"
    return _row(result, worst, text, share_verdict(n, len(amps)), rule)


def _trend_kf_frequency(result: PaperResult, kf) -> dict[str, Any]:
    amps = sorted({a for _, a in kf})
    spreads = [_spread(kf, a) for a in amps]
    rising = [r for _, r in spreads]
    slight = [r and s <= SLIGHT_RATIO for s, r in spreads]
    rule = (
        "per amplitude: NRMSE with the observer strictly increasing with the frequency; "
        f"reproduced if it rises at every amplitude by at most {SLIGHT_RATIO:g}x, partly if "
        "it rises (by any amount) at at least half of them"
    )
    if not amps:
        return _row(result, None, "n/a", NOT_EVALUATED, rule)
    n_rise = sum(rising)
    if all(slight):
        verdict = REPRODUCED
    elif share_verdict(n_rise, len(amps)) != NOT_REPRODUCED:
        verdict = PARTLY
    else:
        verdict = NOT_REPRODUCED
    finite = [s for s, _ in spreads if math.isfinite(s)]
    size = f"by {_fold_range(finite)}x" if finite else "n/a"
    text = f"rises at {n_rise}/{len(amps)} amplitudes, lowest to highest frequency {size}"
    if n_rise and not all(slight):
        text += f" (more than slight: > {SLIGHT_RATIO:g}x)"
    worst = max(finite, default=math.nan)
    return _row(result, worst, text, verdict, rule)


def _constant_r_row(result: PaperResult, linear: dict[str, dict]) -> dict[str, Any]:
    rule = (
        f"(a) peak error of the linear move with constant R within {VALUE_FACTOR:g}x of the "
        f"paper's; (b) velocity-scaled R gives at most {CURE_RATIO:g}x that peak; "
        "both: reproduced, one: partly"
    )
    const, adapt = linear.get(Controller.PID_KF), linear.get(Controller.PID_KF_ADAPTIVE)
    if const is None:
        return _row(result, None, "n/a", NOT_EVALUATED, rule)
    peak = float(const["peak_error_nm"])
    a_ok = value_verdict(peak, result.value) == REPRODUCED
    text = f"peak error {_fmt(peak)} nm with constant R"
    b_ok = False
    if adapt is not None:
        peak_a = float(adapt["peak_error_nm"])
        b_ok = math.isfinite(peak) and math.isfinite(peak_a) and peak_a <= CURE_RATIO * peak
        text += f", {_fmt(peak_a)} nm with adaptive R (paper's move, seed as run)"
    return _row(result, peak, text, share_verdict(int(a_ok) + int(b_ok), 2), rule)


def verdict_counts(rows: Sequence[dict[str, Any]]) -> dict[str, int]:
    """How many comparisons got each verdict, the ``verdicts`` entry of ``summary.json``.

    Parameters
    ----------
    rows : sequence of dict
        From :func:`comparison_rows`.

    Returns
    -------
    dict
        ``{"reproduced": n, "partly": n, "not_reproduced": n}`` (and ``"not_evaluated"``
        when a row was not evaluated).

    Examples
    --------
    >>> verdict_counts([{"verdict": "reproduced"}, {"verdict": "not reproduced"}])
    {'reproduced': 1, 'partly': 0, 'not_reproduced': 1}
    """
    counts = {"reproduced": 0, "partly": 0, "not_reproduced": 0}
    for row in rows:
        key = row["verdict"].replace(" ", "_")
        counts[key] = counts.get(key, 0) + 1
    return counts


def comparison_rows(
    rep: StudyView, paper_results: Sequence[PaperResult] = PAPER_RESULTS
) -> list[dict[str, Any]]:
    """Our results beside the paper's, each with a verdict by the module's documented rules.

    Parameters
    ----------
    rep : StudyView
        The study; only its ``sine_rows()`` and ``linear_rows()`` are read.
    paper_results : sequence of PaperResult
        The paper's reported figures, by key (see
        :data:`~nanostage.studies.paper.data.PAPER_RESULTS`). Unknown keys get a row
        ``"not evaluated"``.

    Returns
    -------
    list of dict
        One row per paper result, in its order, with the keys of :data:`ROW_KEYS`:
        ``key``, ``description``, ``source``, ``unit``, ``paper`` (the number, None for a
        qualitative claim), ``paper_text``, ``ours`` (a number or None; NaN and inf become
        None, so the rows are valid JSON), ``ours_text``, ``verdict`` and ``rule`` (the
        rule applied, in words).

    Examples
    --------
    >>> from nanostage.studies.paper import run_paper  # doctest: +SKIP
    >>> [r["verdict"] for r in comparison_rows(run_paper())][:3]  # doctest: +SKIP
    ['not reproduced', 'not reproduced', 'reproduced']
    """
    sine = rep.sine_rows()
    linear = {r["controller"]: r for r in rep.linear_rows()}
    pid, kf = _grid(sine, Controller.PID), _grid(sine, Controller.PID_KF)
    f0, a0 = HEADLINE_FREQUENCY_HZ, HEADLINE_AMPLITUDE_NM
    head_pid, head_kf = _lookup(pid, f0, a0), _lookup(kf, f0, a0)
    lin_pid = linear.get(Controller.PID, {}).get("nrmse_percent")
    lin_adapt = linear.get(Controller.PID_KF_ADAPTIVE, {}).get("nrmse_percent")
    rows = []
    for res in paper_results:
        key = res.key
        if key == "sine_pid":
            rows.append(_value_row(res, head_pid, f"NRMSE at {f0:g} Hz / {a0:g} nm"))
        elif key == "sine_kf":
            rows.append(_value_row(res, head_kf, f"NRMSE at {f0:g} Hz / {a0:g} nm"))
        elif key == "sine_ratio":
            rows.append(
                _value_row(res, _ratio(head_pid, head_kf), f"NRMSE ratio at {f0:g} Hz / {a0:g} nm")
            )
        elif key == "sine_error_amplitude_ratio":
            rows.append(_amplitude_ratio_row(res, sine))
        elif key == "linear_pid_peak":
            rows.append(_linear_peak_row(res, linear))
        elif key == "linear_ratio_adaptive":
            rows.append(_value_row(res, _ratio(lin_pid, lin_adapt), "NRMSE ratio, linear move"))
        elif key == "trend_pid_amplitude":
            rows.append(_trend_amplitude(res, pid))
        elif key == "trend_kf_amplitude":
            rows.append(_trend_amplitude(res, kf, "PID + observer"))
        elif key == "trend_pid_frequency":
            rows.append(_trend_pid_frequency(res, pid))
        elif key == "trend_kf_frequency":
            rows.append(_trend_kf_frequency(res, kf))
        elif key == "constant_r_oscillation":
            rows.append(_constant_r_row(res, linear))
        else:
            rows.append(_row(res, None, "n/a", NOT_EVALUATED, "no rule for this result"))
    return rows
