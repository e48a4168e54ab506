"""Small file helpers of the studies: CSV text as ``nanostage reproduce`` writes it."""

from __future__ import annotations

import csv
import io
from importlib.metadata import PackageNotFoundError, version
from typing import Any


def csv_text(rows: list[dict[str, Any]]) -> str:
    """Rows as CSV: a header, floats to 6 significant digits, ``\\n`` line ends.

    Parameters
    ----------
    rows : list of dict
        Rows with the same keys (the first row's keys are the columns).

    Returns
    -------
    str
        The CSV text.
    """
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def nanostage_version() -> str:
    """The installed nanostage version (as ``nanostage.__version__``, without importing it).

    Returns
    -------
    str
        The version, ``"0+unknown"`` from a bare source tree.
    """
    try:
        return version("nanostage")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "0+unknown"
