"""A bench folder's ``summary.csv`` read back into the report's summary rows, for
figures and tables redrawn from a published summary without its episode records (a
vision run's ``episodes.jsonl`` is 36 MB and left out of git). Columns the file lacks
(it may come from an older report) are None; rates without their interval bounds get
them from the counts (``summary_rows.rate_intervals``: a Wilson interval needs only the rate
and ``episodes``)."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from .summary_rows import COLUMNS, RATE_COLUMNS, rate_intervals

#: Columns kept as text; ``episodes`` is a count; every other column is a number.
TEXT_COLUMNS = ("suite", "controller", "failures")


def _value(column: str, text: str | None) -> Any:
    if column in TEXT_COLUMNS:
        return text or ""
    if text is None or text == "":
        return None
    return int(text) if column == "episodes" else float(text)


def read_summary_csv(path: Path) -> list[dict[str, Any]]:
    """The rows of the ``summary.csv`` at ``path``, typed as ``summary_rows.summarise`` makes
    them; ValueError naming the file when it lacks the rows' identity and rates."""
    with path.open(newline="", encoding="utf-8") as handle:
        table = list(csv.DictReader(handle))
    needed = {"suite", "controller", "episodes", *RATE_COLUMNS}
    missing = needed - set(table[0] if table else needed)
    if not table or missing:
        raise ValueError(f"{path}: not a bench summary.csv (no rows, or missing {sorted(missing)})")
    rows = []
    for line, entry in enumerate(table, start=2):
        try:
            row = {column: _value(column, entry.get(column)) for column in COLUMNS}
        except ValueError as error:
            raise ValueError(f"{path}:{line}: {error}") from None
        rows.append(row | rate_intervals(row) if row["success_rate_low"] is None else row)
    return rows
