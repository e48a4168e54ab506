"""Small file helpers of the studies: CSV text as ``nanostage reproduce`` writes it."""

from __future__ import annotations

import csv
import io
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
