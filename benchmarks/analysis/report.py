"""A run's report: ``summary.csv`` and ``summary.md`` of its summary rows
(``summary_rows``, ``summary_tables``), and the error, success-vs-budget,
success-vs-threshold (final-step precision), pose-vs-threshold (``suite_plots``) and
Jacobian-tracking (report Figure 3.4, ``episode_plots``) figures. The names to read a
report with are importable from here."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pkm_gym.files.atomic_files import write_text_atomic

from .episode_plots import plot_episode_error, plot_tangents, tangent_record
from .plotting import save_figure
from .suite_plots import (
    has_pose_errors,
    plot_error_vs_iteration,
    plot_pose_vs_threshold,
    plot_success_vs_budget,
    plot_success_vs_threshold,
)
from .summary_rows import COLUMNS, RATE_COLUMNS, THRESHOLDS_PX, precision, summarise
from .summary_tables import COLUMN_MEANINGS, summary_csv, summary_document, summary_markdown

__all__ = [
    "COLUMNS",
    "COLUMN_MEANINGS",
    "RATE_COLUMNS",
    "REPORT_FILES",
    "THRESHOLDS_PX",
    "plot_episode_error",
    "plot_error_vs_iteration",
    "plot_success_vs_budget",
    "plot_success_vs_threshold",
    "plot_tangents",
    "precision",
    "save_figure",
    "summarise",
    "summary_csv",
    "summary_document",
    "summary_markdown",
    "write_report",
]


#: What ``write_report`` writes.
REPORT_FILES = (
    "summary.csv",
    "summary.md",
    "error_vs_iteration.png",
    "success_vs_budget.png",
    "jacobian_tracking.png",
    "success_vs_threshold.png",
    "pose_vs_threshold.png",
)


def write_report(records: list[dict[str, Any]], out_dir: Path) -> list[dict[str, Any]]:
    """summary.csv, summary.md and the plots (``REPORT_FILES``; the pose plot where
    records carry pose errors) into ``out_dir``; returns the rows."""
    rows = summarise(records)
    csv_name, md_name, errors_png, success_png, tangents_png, threshold_png, pose_png = REPORT_FILES
    write_text_atomic(out_dir / csv_name, summary_csv(rows))
    write_text_atomic(out_dir / md_name, summary_document(records, rows))
    plot_error_vs_iteration(records, out_dir / errors_png)
    plot_success_vs_budget(records, out_dir / success_png)
    plot_success_vs_threshold(records, out_dir / threshold_png)
    if has_pose_errors(records):
        plot_pose_vs_threshold(records, out_dir / pose_png)
    record = tangent_record(records)
    if record is not None:
        plot_tangents(record, out_dir / tangents_png)
    return rows
