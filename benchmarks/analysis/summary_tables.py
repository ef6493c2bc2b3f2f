"""The report's summary rows as tables: ``summary.csv``, the markdown table with what
each column means, and ``summary.md`` (the suites, the table, the paired comparisons
of each suite's controllers and the families trained with several seeds)."""

from __future__ import annotations

import csv
import io
from typing import Any

from .seed_groups import family_section
from .statistics import RESAMPLES, PairedComparison, paired_comparisons
from .summary_rows import COLUMNS, RATE_COLUMNS, THRESHOLDS_PX, suites


def summary_csv(rows: list[dict[str, Any]]) -> str:
    """``summary.csv``: the header (``COLUMNS``), then a line per row."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, COLUMNS)
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def _cell(row: dict[str, Any], key: str) -> str:
    """``row[key]`` as the table shows it: a rate as a percentage with its 95 % interval
    ("96% [90-98]"), other numbers to three figures, "-" for None."""
    value = row[key]
    if value is None:
        return "-"
    if key in RATE_COLUMNS:
        low, high = row[f"{key}_low"], row[f"{key}_high"]
        return f"{100 * value:.0f}% [{100 * low:.0f}-{100 * high:.0f}]"
    if isinstance(value, float):
        return f"{value:.3g}" if key != "median_iterations" else f"{value:g}"
    return str(value)


_INTERVAL = ", with its 95 % interval [low-high] (Wilson)"
_POSE = "of the hand from its goal pose (eye-in-hand: of the wrist camera)"
#: The summary table's columns, in order: the row's key, the header, what it means.
TABLE = (
    ("suite", "suite", "the suite's name: env id and options"),
    ("controller", "controller", "the controller spec"),
    ("episodes", "n", "episodes"),
    (
        "success_rate",
        "success",
        "share of episodes the env counted as solved (RMS error within success_px)" + _INTERVAL,
    ),
    (
        "median_iterations",
        "median iters",
        "env steps (exploration included) to success, over the solved episodes",
    ),
    ("p90_iterations", "p90 iters", "90th percentile of the same"),
    (
        "reached_success_px",
        "ever <= success px",
        "share of episodes whose RMS error was within success_px at a step" + _INTERVAL,
    ),
    *(
        (
            f"final_at_{t:g}px",
            f"final <= {t:g} px",
            f"share of episodes whose last-step RMS error is within {t:g} px" + _INTERVAL,
        )
        for t in THRESHOLDS_PX
    ),
    ("median_final_px", "median final px", "median RMS image error at the last step, px"),
    ("p90_final_px", "p90 final px", "90th percentile of the same, px"),
    (
        "median_solved_position_mm",
        "median pose mm",
        f"median final position error {_POSE}, over the solved episodes, mm",
    ),
    ("p90_solved_position_mm", "p90 pose mm", "90th percentile of the same, mm"),
    (
        "median_solved_orientation_deg",
        "median pose deg",
        f"median final orientation error (rotation angle) {_POSE}, over the solved episodes, deg",
    ),
    ("p90_solved_orientation_deg", "p90 pose deg", "90th percentile of the same, deg"),
    (
        "median_joint_path_rad",
        "median path rad",
        "median joint path length, sum of |dq| over the steps, rad",
    ),
    (
        "median_jacobian_cosine",
        "median cos(J u)",
        "median cosine between the controller's estimated and the exact image Jacobian "
        "times the step direction u = dq/|dq| (- for controllers without an estimate)",
    ),
    (
        "wall_ms_per_step",
        "ms/step",
        "mean wall time per step, the controller's and the env's, ms",
    ),
    ("act_ms_per_step", "act ms", "of which the controller's act, ms"),
    ("env_ms_per_step", "env ms", "of which the env's step, less its privileged analysis, ms"),
    (
        "privileged_ms_per_step",
        "privileged ms",
        "of which the env's privileged analysis (the exact Jacobian and pose error the "
        "harness asks for, and the oracles read), ms",
    ),
    ("failures", "failures", "why the others ended, with counts (timeout: the step limit)"),
)
#: What each column of ``summary_markdown`` means, in its order: (header, meaning).
COLUMN_MEANINGS = tuple((header, meaning) for _, header, meaning in TABLE)


def summary_markdown(rows: list[dict[str, Any]]) -> str:
    """The summary table: a row per (suite, controller), a column per statistic."""
    headers = [header for _, header, _ in TABLE]
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for row in rows:
        lines.append("| " + " | ".join(_cell(row, key) for key, _, _ in TABLE) + " |")
    return "\n".join(lines) + "\n"


PAIRED_INTRO = (
    "Each controller of a suite against the suite's first, the reference, on the seeds "
    "both ran: how many tasks both solved, only one solved, neither solved; the exact "
    "two-sided McNemar p-value of the difference in success (a binomial test on the "
    "tasks only one solved: below 0.05, a difference that chance among the tasks would "
    "rarely give); and the median over the tasks both solved of the controller's "
    "iterations less the reference's (negative: fewer), with its percentile bootstrap "
    f"95 % interval ({RESAMPLES} resamples, seeded). How to read them: docs/statistics.md."
)


def paired_line(comparison: PairedComparison) -> str:
    """One paired comparison as a line of summary.md."""
    c, other, reference = comparison, f"`{comparison.other}`", f"`{comparison.reference}`"
    line = (
        f"- {other} against {reference}, {c.tasks} tasks: both solved {c.both}, only "
        f"{other} {c.only_other}, only {reference} {c.only_reference}, neither {c.neither}; "
        f"McNemar p = {c.p_value:.2g}; "
    )
    if c.interval is None:
        return line + "no task both solved to compare iterations"
    low, high = c.interval
    return line + (
        f"iterations {other} less {reference} where both solved: median "
        f"{c.median_iteration_difference:+g} [{low:+g}, {high:+g}]"
    )


def paired_section(records: list[dict[str, Any]]) -> list[str]:
    """summary.md's paired comparisons (``statistics.paired_comparisons``), a list per
    suite; none where no suite ran two controllers on a common seed."""
    comparisons = paired_comparisons(records)
    if not comparisons:
        return []
    lines = ["", "## Paired comparisons", "", PAIRED_INTRO]
    for suite in dict.fromkeys(c.suite for c in comparisons):
        lines += ["", f"### {suite}", ""]
        lines += [paired_line(c) for c in comparisons if c.suite == suite]
    return lines


def summary_document(records: list[dict[str, Any]], rows: list[dict[str, Any]]) -> str:
    """summary.md: a heading, the suites (name, env, options, episodes), the table
    (``summary_markdown``), what each column means, the paired comparisons
    (``paired_section``) and the families trained with several seeds
    (``family_section``)."""
    lines = ["# Benchmark summary", "", "Suites:", ""]
    for suite in suites(records):
        episodes = [r for r in records if r["suite"] == suite]
        first = episodes[0]
        options = ", ".join(f"{k}={v!r}" for k, v in first.get("env_kwargs", {}).items())
        seeds = len({r["seed"] for r in episodes})
        where = f"`{first['env']}`" + (f" ({options})" if options else "")
        lines.append(f"- {suite}: {where}, {seeds} seeds, {len(episodes)} episodes")
    lines += ["", summary_markdown(rows), "Columns:", ""]
    lines += [f"- {name}: {meaning}" for name, meaning in COLUMN_MEANINGS]
    lines += paired_section(records)
    lines += family_section(records)
    return "\n".join(lines) + "\n"
