"""Measured logs of a stage: position and motor current or force over time, in SI units.

:func:`load_log` reads CSV (a header row of column names), MATLAB ``.mat`` (variables are
the columns; ``scipy.io.loadmat``) and Parquet (``pandas.read_parquet``, which needs
``pyarrow``), converts the declared units to SI and checks the samples: every problem is a
``ValueError`` naming the file, the column and the row (1-based data row; for CSV also the
line of the file).

Physical ranges, checked at load time in SI (outside them a log is a unit error or not a
stage log, and the analysis would only overflow or underflow):

- sample period (mean step) in ``[1e-7, 1]`` s: 1 Hz to 10 MHz, the rates of position
  loops and encoder interfaces (a :class:`~nanostage.stage.Stage` takes 1 Hz to 100 MHz);
  sample times within ``1e10`` s of zero (Unix time stamps are 1.7e9 s);
- position and reference within ``10`` m of zero: the longest gantries and linear-motor
  axes travel a few metres, and a position in mm or um read as metres is caught;
- force within ``5e3`` N: the peak force of the largest linear motors of positioning
  stages (``identify`` writes a stage whose current limit, twice the largest input, must
  stay within the :class:`~nanostage.stage.Stage` limit of 1e4 A);
- current within ``1e3`` A;
- at least :data:`MIN_SAMPLES` rows, the one minimum of ``estimate`` and ``identify``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import _validate as check
from ._log_readers import Table, read_csv, read_mat, read_parquet

TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
POSITION_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "nm": 1e-9}
FORCE_UNITS = {"N": 1.0, "mN": 1e-3, "uN": 1e-6, "kN": 1e3}
CURRENT_UNITS = {"A": 1.0, "mA": 1e-3}
FORMATS = ("csv", "mat", "parquet")
_SUFFIX = {".csv": "csv", ".txt": "csv", ".mat": "mat", ".parquet": "parquet", ".pq": "parquet"}
DEFAULT_TIME_TOLERANCE = 0.01
#: fewest rows of a log: the zero-phase 4th-order Butterworth of IDIM-LS needs more than
#: 3 (order + 1) = 15 samples and the Welch spectra of its cutoff rule 16
MIN_SAMPLES = 16
#: physical ranges in SI (see the module docstring for why)
PERIOD_RANGE = (1e-7, 1.0)  # s
TIME_LIMIT = 1e10  # s
POSITION_LIMIT = 10.0  # m
FORCE_LIMIT = 5e3  # N
CURRENT_LIMIT = 1e3  # A
#: the range of a drive gain given as force_scale (N per unit of the force column)
FORCE_SCALE_RANGE = (1e-6, 1e6)


@dataclass(frozen=True, eq=False)
class Log:
    """One measured run of a stage axis, uniformly sampled, SI units.

    Exactly one of ``force`` and ``current`` is given: the drive input per sample, held
    over the following sample period (as the observer assumes).

    Parameters
    ----------
    time : numpy.ndarray
        Sample times (s), strictly increasing, uniform within the loader's tolerance.
    position : numpy.ndarray
        Measured position (m).
    force : numpy.ndarray, optional
        Drive force (N).
    current : numpy.ndarray, optional
        Motor current (A).
    reference : numpy.ndarray, optional
        Reference position of the controller (m).
    source : str
        Where the log came from (file name and columns), for reports.

    Attributes
    ----------
    period : float
        Sample time ``(t[-1] - t[0]) / (N - 1)`` (s).

    Examples
    --------
    >>> import numpy as np
    >>> from nanostage.io import Log
    >>> log = Log(time=np.arange(4) * 1e-3, position=np.zeros(4), force=np.ones(4))
    >>> log.period, log.input_kind
    (0.001, 'force')
    """

    time: np.ndarray
    position: np.ndarray
    force: np.ndarray | None = None
    current: np.ndarray | None = None
    reference: np.ndarray | None = None
    source: str = ""

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        t = check.array_1d("time", self.time, min_length=2)
        n = t.size
        step = np.diff(t)
        if np.any(step <= 0):
            k = int(np.flatnonzero(step <= 0)[0]) + 1
            raise ValueError(
                f"time must be strictly increasing, got t = {t[k]!r} s after {t[k - 1]!r} s "
                f"at row {k + 1}"
            )
        if (self.force is None) == (self.current is None):
            raise ValueError("a log needs exactly one of force and current")
        for name in ("position", "force", "current", "reference"):
            value = getattr(self, name)
            if value is None:
                continue
            arr = check.array_1d(name, value).copy()
            if arr.size != n:
                raise ValueError(f"{name} has {arr.size} samples, time has {n}")
            arr.setflags(write=False)
            set_(self, name, arr)
        t = t.copy()
        t.setflags(write=False)
        set_(self, "time", t)

    @property
    def period(self) -> float:
        """Sample time (s): the mean step ``(t[-1] - t[0]) / (N - 1)``."""
        return float((self.time[-1] - self.time[0]) / (self.time.size - 1))

    @property
    def n_samples(self) -> int:
        """Number of samples ``N``."""
        return int(self.time.size)

    @property
    def input_kind(self) -> str:
        """``"force"`` or ``"current"``: which drive input the log holds."""
        return "force" if self.force is not None else "current"

    @property
    def drive(self) -> np.ndarray:
        """The drive input: ``force`` (N) or ``current`` (A)."""
        return self.force if self.force is not None else self.current  # type: ignore[return-value]

    def segment(self, start: int, stop: int) -> Log:
        """Samples ``start`` to ``stop - 1`` as a new log.

        Parameters
        ----------
        start, stop : int
            Sample indices, ``0 <= start < stop - 1 < N``.

        Returns
        -------
        Log
            The segment (time not shifted).
        """
        start = check.integer("start", start, 0, self.n_samples - 2)
        stop = check.integer("stop", stop, start + 2, self.n_samples)

        def cut(a):
            return None if a is None else a[start:stop]

        return Log(
            time=self.time[start:stop],
            position=self.position[start:stop],
            force=cut(self.force),
            current=cut(self.current),
            reference=cut(self.reference),
            source=f"{self.source}[{start}:{stop}]",
        )

    def split(self, fraction: float = 0.5) -> tuple[Log, Log]:
        """The log cut in two at ``fraction`` of its samples (estimation, validation).

        Parameters
        ----------
        fraction : float
            Share of the samples in the first part, in (0, 1).

        Returns
        -------
        tuple of Log
            First and second part.
        """
        fraction = check.in_range("fraction", fraction, 0.0, 1.0, low_open=True, high_open=True)
        cut = min(max(round(self.n_samples * fraction), 2), self.n_samples - 2)
        return self.segment(0, cut), self.segment(cut, self.n_samples)


def _where(row: int, header_line: int) -> str:
    """``row k`` (1-based data row), with the CSV line when there is one."""
    return f"row {row}" + (f" (line {row + header_line - 1})" if header_line else "")


def _unit(kind: str, unit: str, table: dict[str, float]) -> float:
    if unit not in table:
        raise ValueError(f"{kind} unit must be one of {', '.join(table)}, got {unit!r}")
    return table[unit]


def _format_of(path: Path, file_format: str | None) -> str:
    fmt = file_format or _SUFFIX.get(path.suffix.lower())
    if fmt not in FORMATS:
        raise ValueError(
            f"{path.name}: cannot tell the format from the suffix {path.suffix!r}; "
            f"give file_format (--format) as one of {', '.join(FORMATS)}"
        )
    return fmt


def _read(path: Path, fmt: str, delimiter: str | None) -> Table:
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    try:
        if fmt == "csv":
            return read_csv(path, delimiter)
        if fmt == "mat":
            return read_mat(path)
        return read_parquet(path)
    except OSError as exc:
        raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"{path.name}: not a text CSV file (not UTF-8: byte {exc.object[exc.start]:#04x} "
            f"at offset {exc.start})"
        ) from None


def read_scalars(path: str | os.PathLike, file_format: str | None = None) -> dict[str, float]:
    """The scalar variables of a log file (MATLAB files hold them; others have none).

    Parameters
    ----------
    path : str or os.PathLike
        The log file.
    file_format : {"csv", "mat", "parquet"}, optional
        Format; from the suffix if omitted.

    Returns
    -------
    dict of str to float
        Name to value, e.g. ``{"gtau": 35.15, ...}`` for the EMPS file.
    """
    path = Path(path)
    fmt = _format_of(path, file_format)
    return _read(path, fmt, None).scalars if fmt == "mat" else {}


def _gain(path: Path, force_scale: float | str, scalars: dict[str, float]) -> float:
    """``force_scale`` as a number: given, or the named scalar variable of the file."""
    low, high = FORCE_SCALE_RANGE
    if isinstance(force_scale, str):
        if force_scale not in scalars:
            known = ", ".join(scalars) if scalars else "none"
            raise ValueError(
                f"{path.name}: force_scale (--force-scale) {force_scale!r} is neither a number "
                f"nor a scalar variable of the file (scalars: {known})"
            )
        what, gain = f"{force_scale!r} = {scalars[force_scale]!r}", scalars[force_scale]
    else:
        what, gain = repr(force_scale), check.finite("force_scale", force_scale)
    if not (math.isfinite(gain) and low <= abs(gain) <= high):
        raise ValueError(
            f"{path.name}: force_scale (--force-scale) {what} must be a drive gain of magnitude "
            f"in [{low:g}, {high:g}] (N per unit of the force column)"
        )
    return float(gain)


def _check_range(
    fname: str, name: str, raw: np.ndarray, scale: float, limit: float, unit: str, hint: str, where
) -> None:
    """Refuse the first sample whose SI value ``raw * scale`` lies outside ``[-limit, limit]``
    (compared as ``|raw| > limit / |scale|``, so that no product can overflow)."""
    bad = np.flatnonzero(np.abs(raw) > limit / abs(scale))
    if bad.size:
        k = int(bad[0])
        value = float(raw[k])
        si = "" if scale == 1.0 else f" (= {value * scale:.6g} {unit})"
        raise ValueError(
            f"{fname}: column {name!r} at {where(k + 1)}: {value:.6g}{si} is outside the "
            f"physical range [-{limit:g}, {limit:g}] {unit}; check the column and {hint}"
        )


def load_log(
    path: str | os.PathLike,
    *,
    time_column: str = "t",
    position_column: str = "position",
    force_column: str | None = None,
    current_column: str | None = None,
    reference_column: str | None = None,
    time_unit: str = "s",
    position_unit: str = "m",
    force_unit: str = "N",
    current_unit: str = "A",
    force_scale: float | str = 1.0,
    file_format: str | None = None,
    delimiter: str | None = None,
    time_tolerance: float = DEFAULT_TIME_TOLERANCE,
) -> Log:
    """Read a measured log (CSV, MATLAB ``.mat`` or Parquet) into a :class:`Log` in SI.

    Without ``force_column`` and ``current_column`` the drive input is the column
    ``force`` if present, else ``current``. The reference is read from
    ``reference_column``, or from a column named ``reference`` when there is one.

    Parameters
    ----------
    path : str or os.PathLike
        The log file.
    time_column, position_column : str
        Names of the time and position columns (MATLAB: variable names).
    force_column, current_column : str, optional
        Name of the drive input column; at most one of them.
    reference_column : str, optional
        Name of the reference-position column.
    time_unit : {"s", "ms", "us"}
        Unit of the time column.
    position_unit : {"m", "mm", "um", "nm"}
        Unit of the position and reference columns.
    force_unit : {"N", "mN", "uN", "kN"}
        Unit of the force column (after ``force_scale``).
    current_unit : {"A", "mA"}
        Unit of the current column.
    force_scale : float or str
        Gain applied to the force column, e.g. a drive gain in N/V when the column is a
        voltage command, of magnitude in ``[1e-6, 1e6]``; or the name of a scalar
        variable of the ``.mat`` file holding it (EMPS: ``"gtau"``, 35.15 N/V).
    file_format : {"csv", "mat", "parquet"}, optional
        Format; from the suffix if omitted (``.csv``/``.txt``, ``.mat``, ``.parquet``).
    delimiter : str, optional
        CSV field separator; sniffed from the header (``,`` ``;`` tab or space) if omitted.
    time_tolerance : float
        Largest allowed deviation of a sample step from the median step, as a fraction
        of it, in (0, 1).

    Returns
    -------
    Log
        Arrays in s, m, N or A; ``period`` the mean sample step.

    Raises
    ------
    ValueError
        Unreadable or damaged file, unknown column or unit, NaN or non-number (column
        and row named), a value outside the physical ranges of the module docstring
        (column, row and value named), fewer than :data:`MIN_SAMPLES` rows, time not
        strictly increasing or irregular beyond ``time_tolerance`` (row named), columns
        of different lengths.

    Examples
    --------
    The EMPS benchmark (force ``tau = gtau * vir``)::

        log = load_log("DATA_EMPS.mat", time_column="t", position_column="qm",
                       force_column="vir", reference_column="qg", force_scale="gtau")
    """
    path = Path(path)
    fmt = _format_of(path, file_format)
    tol = check.in_range("time_tolerance", time_tolerance, 0.0, 1.0, low_open=True, high_open=True)
    t_scale = _unit("time", time_unit, TIME_UNITS)
    x_scale = _unit("position", position_unit, POSITION_UNITS)
    f_scale = _unit("force", force_unit, FORCE_UNITS)
    i_scale = _unit("current", current_unit, CURRENT_UNITS)
    if force_column is not None and current_column is not None:
        raise ValueError("give force_column or current_column, not both")
    table = _read(path, fmt, delimiter)
    columns, header_line = table.columns, table.header_line

    def column(name: str, option: str) -> np.ndarray:
        if name not in columns:
            available = ", ".join(columns) if columns else "none"
            if name in table.skipped:
                raise ValueError(
                    f"{path.name}: {name!r} ({option}) is not a numeric column but "
                    f"{table.skipped[name]} (numeric columns: {available})"
                )
            extra = f"; not columns: {', '.join(table.skipped)}" if table.skipped else ""
            raise ValueError(
                f"{path.name}: no column {name!r} for {option} (columns: {available}{extra})"
            )
        return columns[name]

    if force_column is None and current_column is None:
        if "force" in columns:
            force_column = "force"
        elif "current" in columns:
            current_column = "current"
        else:
            raise ValueError(
                f"{path.name}: no 'force' or 'current' column; name the drive input with "
                f"force_column or current_column (--force-column, --current-column; "
                f"columns: {', '.join(columns) if columns else 'none'})"
            )
    if current_column is not None and (isinstance(force_scale, str) or force_scale != 1.0):
        raise ValueError(
            f"{path.name}: force_scale (--force-scale) applies to a force column; this log's "
            f"drive is the current column {current_column!r}"
        )
    gain = 1.0 if current_column is not None else _gain(path, force_scale, table.scalars)

    picked = {"time": (time_column, "time_column"), "position": (position_column, "position")}
    if force_column is not None:
        picked["force"] = (force_column, "force_column")
    else:
        picked["current"] = (current_column, "current_column")  # type: ignore[assignment]
    if reference_column is not None:
        picked["reference"] = (reference_column, "reference_column")
    elif "reference" in columns:
        picked["reference"] = ("reference", "reference")
    arrays = {key: column(name, option) for key, (name, option) in picked.items()}
    n = arrays["time"].size
    for key, (name, _) in picked.items():
        if arrays[key].size != n:
            raise ValueError(
                f"{path.name}: column {name!r} has {arrays[key].size} samples, "
                f"{time_column!r} has {n}"
            )
    if n < MIN_SAMPLES:
        raise ValueError(f"{path.name}: the log has {n} rows; a log needs at least {MIN_SAMPLES}")

    def where(row: int) -> str:
        return _where(row, header_line)

    scales = {
        "time": (t_scale, TIME_LIMIT, "s", "time_unit (--time-unit)"),
        "position": (x_scale, POSITION_LIMIT, "m", "position_unit (--position-unit)"),
        "reference": (x_scale, POSITION_LIMIT, "m", "position_unit (--position-unit)"),
        "force": (
            gain * f_scale,
            FORCE_LIMIT,
            "N",
            "force_unit, force_scale (--force-unit, --force-scale)",
        ),
        "current": (i_scale, CURRENT_LIMIT, "A", "current_unit (--current-unit)"),
    }
    for key, (name, _) in picked.items():
        arr = arrays[key]
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            kind = "NaN" if np.isnan(arr[bad[0]]) else "an infinite value"
            raise ValueError(f"{path.name}: {kind} in column {name!r} at {where(bad[0] + 1)}")
        _check_range(path.name, name, arr, *scales[key], where)
    t = arrays["time"] * t_scale
    step = np.diff(t)
    if np.any(step <= 0):
        k = int(np.flatnonzero(step <= 0)[0]) + 1
        raise ValueError(
            f"{path.name}: time is not increasing at {where(k + 1)}: column {time_column!r} "
            f"is {float(arrays['time'][k])!r} after {float(arrays['time'][k - 1])!r}"
        )
    period = float((t[-1] - t[0]) / (n - 1))
    # the mean step of time stamps carries their rounding: 1e-9 of slack at the bounds
    if not PERIOD_RANGE[0] * (1 - 1e-9) <= period <= PERIOD_RANGE[1] * (1 + 1e-9):
        raise ValueError(
            f"{path.name}: the sample period of column {time_column!r} is {period:.6g} s "
            f"(time_unit {time_unit}), outside the physical range [{PERIOD_RANGE[0]:g}, "
            f"{PERIOD_RANGE[1]:g}] s; check the column and time_unit (--time-unit)"
        )
    # judged against the median step: one gap must not shift the nominal rate
    nominal = float(np.median(step))
    dev = np.abs(step - nominal) / nominal
    if np.any(dev > tol):
        k = int(np.argmax(dev > tol)) + 1
        raise ValueError(
            f"{path.name}: irregular sample time at {where(k + 1)}: step {step[k - 1]:.6g} s "
            f"against the median {nominal:.6g} s (time_tolerance {tol:.3g} of it); resample "
            f"the log to a uniform rate"
        )
    names = {key: name for key, (name, _) in picked.items()}
    source = f"{path.name} (" + ", ".join(f"{k}={v}" for k, v in names.items()) + ")"
    return Log(
        time=t,
        position=arrays["position"] * x_scale,
        force=None if force_column is None else arrays["force"] * (gain * f_scale),
        current=None if current_column is None else arrays["current"] * i_scale,
        reference=None if "reference" not in arrays else arrays["reference"] * x_scale,
        source=source,
    )
