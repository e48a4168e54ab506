"""The file readers behind :func:`nanostage.io.load_log`: CSV, MATLAB ``.mat``, Parquet.

Each reader returns a :class:`Table` (columns as 1-D float arrays, scalar variables, the
CSV header line, and the variables that are not columns with the reason) or raises a
``ValueError`` naming the file. A damaged or foreign file is refused here, whatever the
third-party parser raises on it: scipy and pyarrow raise their own error types (and
``struct``/``zlib``/``MemoryError`` on a corrupt header), none of which may reach the user.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class Table:
    """What a reader found in a log file.

    Parameters
    ----------
    columns : dict of str to numpy.ndarray
        Numeric columns (1-D float64), by name.
    scalars : dict of str to float
        Scalar variables (MATLAB files), e.g. a drive gain.
    header_line : int
        Line of the first data row (CSV), 0 for the binary formats.
    skipped : dict of str to str
        Variables or columns that are not numeric columns, with what they are.
    """

    columns: dict[str, np.ndarray]
    scalars: dict[str, float] = field(default_factory=dict)
    header_line: int = 0
    skipped: dict[str, str] = field(default_factory=dict)


def read_csv(path: Path, delimiter: str | None) -> Table:
    """Read a CSV (or whitespace/semicolon separated) text log with a header row.

    Blank lines and lines starting with ``#`` before the header are skipped; an empty
    cell is NaN (refused later, with its row).

    Parameters
    ----------
    path : pathlib.Path
        The file.
    delimiter : str, optional
        Field separator; sniffed from the header row if omitted.

    Returns
    -------
    Table
        The columns by header name.
    """
    with path.open(newline="", encoding="utf-8-sig") as fh:
        lines = fh.read().splitlines()
    first = 0
    while first < len(lines) and (not lines[first].strip() or lines[first].lstrip()[0] == "#"):
        first += 1
    if first == len(lines):
        raise ValueError(f"{path.name}: no header row (the file is empty)")
    if "\x00" in lines[first]:
        raise ValueError(f"{path.name}: not a text CSV file (NUL bytes in the header)")
    if delimiter is None:
        try:
            delimiter = csv.Sniffer().sniff(lines[first], delimiters=",;\t ").delimiter
        except csv.Error:
            delimiter = ","
    try:
        return _parse_csv(path, lines, first, delimiter)
    except csv.Error as exc:  # NUL bytes, a field over the csv module's size limit, ...
        raise ValueError(f"{path.name}: not a readable CSV file ({exc})") from None


def _parse_csv(path: Path, lines: list[str], first: int, delimiter: str) -> Table:
    rows = csv.reader(lines[first:], delimiter=delimiter, skipinitialspace=True)
    header = [h.strip() for h in next(rows)]
    if len(set(header)) != len(header):
        dup = next(h for h in header if header.count(h) > 1)
        raise ValueError(f"{path.name}: column {dup!r} appears twice in the header")
    data: list[list[float]] = []
    for i, row in enumerate(rows):
        line = first + 2 + i
        if not row or (len(row) == 1 and not row[0].strip()):
            continue
        if len(row) != len(header):
            raise ValueError(
                f"{path.name}: row {len(data) + 1} (line {line}) has {len(row)} fields, "
                f"the header has {len(header)}"
            )
        values = []
        for name, cell in zip(header, row, strict=True):
            text = cell.strip()
            try:
                values.append(float(text) if text else math.nan)
            except ValueError:
                raise ValueError(
                    f"{path.name}: column {name!r} row {len(data) + 1} (line {line}) is not a "
                    f"number: {cell[:40]!r}"
                ) from None
        data.append(values)
    arr = np.array(data, dtype=np.float64).reshape(len(data), len(header))
    return Table({name: arr[:, j] for j, name in enumerate(header)}, header_line=first + 2)


def read_mat(path: Path) -> Table:
    """Read a MATLAB 4/5/7 ``.mat`` file (``scipy.io.loadmat``): vectors are columns.

    Real numeric (and logical) vectors are columns, 1x1 numeric variables are scalars;
    matrices, text, complex numbers, structs and cells are listed as skipped.

    Parameters
    ----------
    path : pathlib.Path
        The file.

    Returns
    -------
    Table
        Columns and scalar variables by name.
    """
    from scipy.io import loadmat

    try:
        raw = loadmat(path, squeeze_me=False)
    except Exception as exc:  # MatReadError, struct.error, zlib.error, MemoryError, ...
        raise ValueError(f"{path.name}: not a readable MATLAB file ({_short(exc)})") from None
    table = Table({})
    for name, value in raw.items():
        if name.startswith("__"):
            continue
        if not isinstance(value, np.ndarray) or value.dtype.kind not in "biuf":
            kind = getattr(getattr(value, "dtype", None), "kind", "")
            what = {"U": "text", "S": "text", "c": "complex", "O": "a cell or struct"}
            table.skipped[name] = what.get(kind, type(value).__name__)
            continue
        if value.size == 1:
            table.scalars[name] = float(value.ravel()[0])
        elif value.ndim <= 2 and min(value.shape) == 1:
            table.columns[name] = value.astype(np.float64).ravel()
        else:
            table.skipped[name] = "x".join(str(s) for s in value.shape) + " matrix"
    return table


def read_parquet(path: Path) -> Table:
    """Read a Parquet file (``pandas.read_parquet``, needs ``pyarrow``).

    Numeric and boolean columns are columns (missing values NaN); text, dates and other
    types are listed as skipped.

    Parameters
    ----------
    path : pathlib.Path
        The file.

    Returns
    -------
    Table
        The columns by name.
    """
    try:
        import pandas as pd

        frame = pd.read_parquet(path)
    except ImportError as exc:
        raise ValueError(
            f"{path.name}: reading Parquet needs pandas with pyarrow "
            f"(pip install 'nanostage[parquet]'): {exc}"
        ) from None
    except Exception as exc:  # pyarrow raises its own error types on a damaged file
        raise ValueError(f"{path.name}: not a readable Parquet file ({_short(exc)})") from None
    table = Table({})
    names = [str(n) for n in frame.columns]
    for j, name in enumerate(names):
        if names.count(name) > 1:
            raise ValueError(f"{path.name}: column {name!r} appears twice")
        series = frame.iloc[:, j]
        if series.dtype.kind not in "biuf" and not pd.api.types.is_numeric_dtype(series.dtype):
            table.skipped[name] = str(series.dtype)
            continue
        try:
            table.columns[name] = series.to_numpy(dtype=np.float64, na_value=np.nan)
        except (TypeError, ValueError):
            table.skipped[name] = str(series.dtype)
    return table


def _short(exc: BaseException) -> str:
    """The first line of an exception's message, at most 120 characters."""
    text = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
    return text[:120]
