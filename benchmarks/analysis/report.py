"""Summaries and plots of benchmark episode records: a row per suite x controller (rates
with their 95 % intervals, final pose errors), the paired comparisons of each suite's
controllers, and the error, success-vs-budget, success-vs-threshold (final-step
precision), pose-vs-threshold and Jacobian-tracking (report Figure 3.4) figures."""

from __future__ import annotations

import csv
import functools
import io
import textwrap
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from pkm_gym.atomic_files import atomic_path, write_text_atomic

from ..records import final_px
from .seed_groups import family_section
from .statistics import (
    RESAMPLES,
    PairedComparison,
    paired_comparisons,
    wilson_interval,
)

if TYPE_CHECKING:
    import matplotlib.pyplot as plt


#: The resolution of the saved figures (dots per inch).
DPI = 110


@functools.cache
def _pyplot() -> ModuleType:
    """matplotlib's pyplot, on the Agg backend: imported by the first plot, not with this
    module, so that a bench run imports matplotlib only for its report."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot

    return matplotlib.pyplot


def _subplots(*args: Any, **kwargs: Any) -> tuple[plt.Figure, Any]:
    """pyplot's ``subplots`` at ``DPI``: laid out at the resolution it is saved at, a
    figure's text is measured once for both (a tenth less drawing time than at 100 dpi)."""
    return _pyplot().subplots(*args, dpi=DPI, **kwargs)


#: Final-step error thresholds (px) of the precision columns and their plot.
THRESHOLDS_PX = (1.0, 2.0, 5.0, 10.0)
#: A controller's colour in the plots: RGBA.
Colour = tuple[float, float, float, float]
#: The columns that are rates (fractions of the episodes), each with a 95 % interval.
RATE_COLUMNS = (
    "success_rate",
    "reached_success_px",
    *(f"final_at_{t:g}px" for t in THRESHOLDS_PX),
)
#: The records' final pose error fields (``episode.final_pose_error``) and their units.
POSE_FIELDS = (
    ("final_position_error_mm", "position", "mm"),
    ("final_orientation_error_deg", "orientation", "deg"),
)
#: The pose columns: median and p90 of each pose field over the solved episodes.
POSE_COLUMNS = [
    f"{statistic}_solved_{name}_{unit}"
    for _, name, unit in POSE_FIELDS
    for statistic in ("median", "p90")
]
#: summary.csv's columns: the first ones as they always were, then the pose columns and
#: the rates' interval bounds (``<rate>_low``, ``<rate>_high``).
COLUMNS = [
    "suite",
    "controller",
    "episodes",
    "success_rate",
    "median_iterations",
    "p90_iterations",
    "reached_success_px",
    *(f"final_at_{t:g}px" for t in THRESHOLDS_PX),
    "median_final_px",
    "p90_final_px",
    "median_joint_path_rad",
    "median_jacobian_cosine",
    "wall_ms_per_step",
    "act_ms_per_step",
    "env_ms_per_step",
    "privileged_ms_per_step",
    "failures",
    *POSE_COLUMNS,
    *(f"{rate}_{bound}" for rate in RATE_COLUMNS for bound in ("low", "high")),
]


def _groups(records: list[dict[str, Any]]) -> dict[tuple[str, str], list[dict[str, Any]]]:
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for record in records:
        groups.setdefault((record["suite"], record["controller"]), []).append(record)
    return groups


def _statistic(
    reduce: Callable[[list[float]], Any], episodes: list[dict[str, Any]], key: str
) -> float | None:
    """``reduce`` over the episodes' ``key``, those without one (a crashed worker's)
    left out (and records older than the key); None if none has one."""
    values = [e[key] for e in episodes if e.get(key) is not None]
    return float(reduce(values)) if values else None


def precision(episodes: list[dict[str, Any]]) -> dict[str, float | None]:
    """Fraction of ``episodes`` whose final-step error is within each of ``THRESHOLDS_PX``
    (``final_at_<t>px``), fraction that ever came within the env's ``success_px``
    (``reached_success_px``, first contact), and the median and p90 final error (px).
    Crashed episodes (no errors) count as misses and are left out of the error figures."""
    finals = [final_px(e) for e in episodes]
    known = np.array([f for f in finals if f is not None], dtype=float)
    reached = [
        bool(e.get("errors_px"))
        and min(e["errors_px"]) <= e.get("env_kwargs", {}).get("success_px", 1.0)
        for e in episodes
    ]
    row: dict[str, float | None] = {"reached_success_px": float(np.mean(reached))}
    for threshold in THRESHOLDS_PX:
        row[f"final_at_{threshold:g}px"] = float((known <= threshold).sum() / len(episodes))
    row["median_final_px"] = float(np.median(known)) if len(known) else None
    row["p90_final_px"] = float(np.percentile(known, 90)) if len(known) else None
    return row


def pose_statistics(episodes: list[dict[str, Any]]) -> dict[str, float | None]:
    """``POSE_COLUMNS``: the median and p90 of the final position (mm) and orientation
    (deg) errors over the solved episodes that record them (None where none does, as in
    records older than the fields)."""
    solved = [e for e in episodes if e["success"]]
    row: dict[str, float | None] = {}
    for key, name, unit in POSE_FIELDS:
        row[f"median_solved_{name}_{unit}"] = _statistic(np.median, solved, key)
        row[f"p90_solved_{name}_{unit}"] = _statistic(
            lambda values: np.percentile(values, 90), solved, key
        )
    return row


def rate_intervals(row: dict[str, Any]) -> dict[str, float]:
    """The 95 % Wilson interval of each rate of ``row`` (``RATE_COLUMNS``, fractions of
    its ``episodes``): ``<rate>_low`` and ``<rate>_high``."""
    bounds = {}
    for rate in RATE_COLUMNS:
        low, high = wilson_interval(round(row[rate] * row["episodes"]), row["episodes"])
        bounds[f"{rate}_low"], bounds[f"{rate}_high"] = low, high
    return bounds


def summarise(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (suite, controller), in first-seen order. Iteration and pose
    statistics are over the successful episodes (failed ones run to the step limit or
    stop early); every rate has its 95 % interval (``rate_intervals``)."""
    rows = []
    for (suite, controller), episodes in _groups(records).items():
        solved = [e["iterations"] for e in episodes if e["success"]]
        cosines = [c for e in episodes for c in (e["jacobian_cosines"] or []) if c is not None]
        failures = Counter(e["failure"] for e in episodes if e["failure"])
        row = {
            "suite": suite,
            "controller": controller,
            "episodes": len(episodes),
            "success_rate": len(solved) / len(episodes),
            "median_iterations": float(np.median(solved)) if solved else None,
            "p90_iterations": float(np.percentile(solved, 90)) if solved else None,
            **precision(episodes),
            "median_joint_path_rad": _statistic(np.median, episodes, "joint_path_rad"),
            "median_jacobian_cosine": float(np.median(cosines)) if cosines else None,
            "wall_ms_per_step": _statistic(np.mean, episodes, "wall_ms_per_step"),
            "act_ms_per_step": _statistic(np.mean, episodes, "act_ms_per_step"),
            "env_ms_per_step": _env_ms(episodes),
            "privileged_ms_per_step": _statistic(np.mean, episodes, "privileged_ms_per_step"),
            "failures": ", ".join(f"{k} {v}" for k, v in sorted(failures.items())),
            **pose_statistics(episodes),
        }
        rows.append(row | rate_intervals(row))
    return rows


def _env_ms(episodes: list[dict[str, Any]]) -> float | None:
    """Mean env step time per step less the privileged analysis in it, ms."""
    steps = [
        e["env_ms_per_step"] - (e.get("privileged_ms_per_step") or 0.0)
        for e in episodes
        if e.get("env_ms_per_step") is not None
    ]
    return float(np.mean(steps)) if steps else None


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


def summary_csv(rows: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, COLUMNS)
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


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
    for suite in _suites(records):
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


def _suites(records: list[dict[str, Any]]) -> list[str]:
    return list(dict.fromkeys(record["suite"] for record in records))


def _controllers(records: list[dict[str, Any]]) -> list[str]:
    return list(dict.fromkeys(record["controller"] for record in records))


def _grid(count: int, columns: int = 3) -> tuple[plt.Figure, np.ndarray]:
    columns = min(count, columns)
    rows = -(-count // columns)
    figure, axes = _subplots(rows, columns, figsize=(5 * columns, 3.6 * rows), squeeze=False)
    for axis in axes.ravel()[count:]:
        axis.set_visible(False)
    return figure, axes.ravel()


#: Iteration axes turn logarithmic past this many steps (linear below it), so that
#: controllers that finish in a few steps do not pile up at the left of a 200-step axis.
LINEAR_STEPS = 10


def iteration_axis(axis: plt.Axes, last: float) -> None:
    """Make ``axis``'s x an iteration axis up to ``last``: linear to ``LINEAR_STEPS``, then
    logarithmic, where it reaches further than three times that."""
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    if last <= 3 * LINEAR_STEPS:
        axis.set_xlim(0, max(last, 1))
        return
    axis.set_xscale("symlog", linthresh=LINEAR_STEPS, linscale=1.0)
    ticks = [t for t in (0, 2, 4, 6, 8, 10, 20, 50, 100, 200, 500, 1000, 2000) if t <= last]
    axis.xaxis.set_major_locator(FixedLocator(ticks))
    axis.xaxis.set_major_formatter(ScalarFormatter())
    axis.xaxis.set_minor_formatter(NullFormatter())
    axis.set_xlim(0, last)


def _plot_per_suite(
    records: list[dict[str, Any]],
    path: Path,
    draw: Callable[[plt.Axes, list[dict[str, Any]], Colour, str, float], None],
    finish: Callable[[plt.Axes, str], None],
    caption: str = "",
    extra_legend: list | None = None,
    columns: int = 3,
) -> None:
    """A panel per suite: ``draw(axis, episodes, colour, controller, width)`` for each
    controller that ran on it (a colour of its own, up to 20; the first drawn widest, so
    that a later line on top of it leaves it showing), then ``finish(axis, suite)``; one
    legend for the figure, right of the panels (with ``extra_legend`` handles after the
    controllers), and ``caption`` below them; ``columns`` panels a row at most."""
    suites, names = _suites(records), _controllers(records)
    figure, axes = _grid(len(suites), columns)
    groups = _groups(records)
    palette = _pyplot().get_cmap("tab10" if len(names) <= 10 else "tab20")  # tab10: the C0-C9 cycle
    for axis, suite in zip(axes, suites, strict=False):
        for colour, name in enumerate(names):
            episodes = groups.get((suite, name))
            if episodes:
                width = max(1.0, 2.4 - 0.3 * colour)
                draw(axis, episodes, palette(colour % palette.N), name, width)
        finish(axis, suite)
        axis.set_title(suite, fontsize=9)
        axis.grid(alpha=0.3)
    handles: dict[str, Any] = {}
    for axis in axes[: len(suites)]:
        for handle, label in zip(*axis.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    for handle in extra_legend or []:
        handles.setdefault(handle.get_label(), handle)
    figure.tight_layout()
    figure.legend(
        list(handles.values()),
        list(handles),
        loc="upper left",
        bbox_to_anchor=(1.0, 1.0),
        fontsize=8,
        frameon=False,
    )
    if caption:
        text = "\n".join(textwrap.wrap(caption, 45 * min(len(suites), columns) + 40))
        figure.text(0.01, 0.0, text, fontsize=8, va="top", ha="left")
    save_figure(figure, path)


def plot_error_vs_iteration(records: list[dict[str, Any]], path: Path) -> None:
    """Median RMS error (px) against iteration, quartiles shaded, per controller; an
    episode that has ended keeps its final error."""

    def draw(
        axis: plt.Axes, episodes: list[dict[str, Any]], colour: Colour, name: str, width: float
    ) -> None:
        episodes = [e for e in episodes if e["errors_px"]]  # a crashed worker's has none
        if not episodes:
            return
        length = max(len(e["errors_px"]) for e in episodes)
        padded = np.array(
            [
                e["errors_px"] + [e["errors_px"][-1]] * (length - len(e["errors_px"]))
                for e in episodes
            ]
        )
        low, mid, high = np.percentile(np.maximum(padded, 1e-3), [25, 50, 75], axis=0)
        steps = np.arange(length)
        axis.plot(steps, mid, color=colour, lw=width, label=name, zorder=2 + width)
        axis.fill_between(steps, low, high, color=colour, alpha=0.2)

    def finish(axis: plt.Axes, suite: str) -> None:
        axis.set_yscale("log")
        threshold = next(r for r in records if r["suite"] == suite)["env_kwargs"].get(
            "success_px", 1.0
        )
        axis.axhline(threshold, color="gray", lw=0.8, ls="--", label="success threshold")
        iteration_axis(axis, _longest(records, suite))
        axis.set_xlabel("iteration (env steps)")
        axis.set_ylabel("RMS image error (px)")

    from matplotlib.patches import Patch

    band = Patch(color="gray", alpha=0.3, label="shaded: middle half of the episodes")
    caption = (
        "Line: median over the suite's episodes of the RMS image error at each iteration; "
        "shaded: 25th to 75th percentile. An episode that has ended keeps its final error."
    )
    _plot_per_suite(records, path, draw, finish, caption, [band])


def _longest(records: list[dict[str, Any]], suite: str) -> int:
    """The most iterations of an episode of ``suite``."""
    return max(r["iterations"] for r in records if r["suite"] == suite)


def plot_success_vs_budget(records: list[dict[str, Any]], path: Path) -> None:
    """Fraction of episodes solved within an iteration budget, per controller."""

    def draw(
        axis: plt.Axes, episodes: list[dict[str, Any]], colour: Colour, name: str, width: float
    ) -> None:
        budgets = np.arange(0, _longest(records, episodes[0]["suite"]) + 1)
        solved = np.array([e["iterations"] if e["success"] else np.inf for e in episodes])
        rate = [(solved <= b).mean() for b in budgets]
        axis.step(budgets, rate, where="post", color=colour, lw=width, label=name, zorder=2 + width)

    def finish(axis: plt.Axes, suite: str) -> None:
        axis.set_ylim(0, 1.02)
        iteration_axis(axis, _longest(records, suite))
        axis.set_xlabel("iteration budget (env steps)")
        axis.set_ylabel("success rate")

    caption = "Share of the suite's episodes solved within each iteration budget."
    _plot_per_suite(records, path, draw, finish, caption)


def plot_success_vs_threshold(records: list[dict[str, Any]], path: Path) -> None:
    """Fraction of episodes whose final-step error is within a threshold (px, log
    scale), per controller; the env's success threshold dashed."""
    thresholds = np.logspace(-2, 2.5, 200)

    def draw(
        axis: plt.Axes, episodes: list[dict[str, Any]], colour: Colour, name: str, width: float
    ) -> None:
        finals = np.array([f for f in map(final_px, episodes) if f is not None], dtype=float)
        rate = [(finals <= t).sum() / len(episodes) for t in thresholds]
        axis.step(
            thresholds, rate, where="post", color=colour, lw=width, label=name, zorder=2 + width
        )

    def finish(axis: plt.Axes, suite: str) -> None:
        axis.set_xscale("log")
        axis.set_ylim(0, 1.02)
        threshold = next(r for r in records if r["suite"] == suite)["env_kwargs"].get(
            "success_px", 1.0
        )
        axis.axvline(threshold, color="gray", lw=0.8, ls="--", label="success threshold")
        axis.set_xlabel("threshold on the final RMS image error (px)")
        axis.set_ylabel("fraction of episodes within it")

    caption = "Share of the suite's episodes whose last-step RMS error is within each threshold."
    _plot_per_suite(records, path, draw, finish, caption)


def has_pose_errors(records: list[dict[str, Any]]) -> bool:
    """Whether any record carries a final pose error (records older than it do not)."""
    return any(r.get(key) is not None for r in records for key, _, _ in POSE_FIELDS)


def plot_pose_vs_threshold(records: list[dict[str, Any]], path: Path) -> None:
    """A row of two panels per suite: the fraction of episodes whose final position
    error (mm) and orientation error (deg) from the goal pose is within a threshold
    (log scale), per controller; episodes without one (crashed, older) count as misses."""
    thresholds = np.logspace(-3, 3, 240)
    panels: dict[str, tuple[str, str, str]] = {}
    relabelled = []
    for suite in _suites(records):
        episodes = [r for r in records if r["suite"] == suite]
        for key, name, unit in POSE_FIELDS:
            panels[f"{suite}: {name}"] = key, name, unit
            relabelled += [r | {"suite": f"{suite}: {name}"} for r in episodes]

    def draw(
        axis: plt.Axes, episodes: list[dict[str, Any]], colour: Colour, name: str, width: float
    ) -> None:
        key = panels[episodes[0]["suite"]][0]
        finals = np.array([e[key] for e in episodes if e.get(key) is not None], dtype=float)
        rate = [(finals <= t).sum() / len(episodes) for t in thresholds]
        axis.step(
            thresholds, rate, where="post", color=colour, lw=width, label=name, zorder=2 + width
        )

    def finish(axis: plt.Axes, panel: str) -> None:
        _, name, unit = panels[panel]
        axis.set_xscale("log")
        axis.set_ylim(0, 1.02)
        axis.set_xlabel(f"threshold on the final {name} error ({unit})")
        axis.set_ylabel("fraction of episodes within it")

    caption = (
        "Share of the suite's episodes whose last-step pose error is within each threshold: "
        "the hand's position and orientation from its goal pose (eye-in-hand: the wrist "
        "camera's), from the simulator."
    )
    _plot_per_suite(relabelled, path, draw, finish, caption, columns=2)


def tangent_record(records: list[dict[str, Any]], controller: str = "pkm") -> dict | None:
    """The first episode of ``controller`` (spec name) that kept its tangents."""
    for record in records:
        if record["controller"].split("[")[0] == controller and "tangents" in record:
            return record
    return None


def _coordinate_name(index: int) -> str:
    """Feature coordinate ``index`` of (x1, y1, x2, y2, ...): ``"x2 (point 2)"``."""
    return f"{'xy'[index % 2]}{index // 2 + 1} (point {index // 2 + 1})"


def tangent_steps(record: dict[str, Any]) -> np.ndarray | None:
    """The env step (0 = the start) at whose configuration each of the record's tangents
    was taken: the steps the controller was not exploring, or None where their count
    differs from the tangents'."""
    count = len(record["tangents"]["exact"])
    steps = [i for i, phase in enumerate(record.get("phases", [])) if phase != "explore"]
    return np.array(steps) if len(steps) == count else None


def _shade_exploration(axis: plt.Axes, record: dict[str, Any], label: bool) -> None:
    exploring = [i for i, phase in enumerate(record.get("phases", [])) if phase == "explore"]
    for index, step in enumerate(exploring):
        axis.axvspan(
            step - 0.5,
            step + 0.5,
            color="C1",
            alpha=0.15,
            lw=0,
            label="exploration" if label and index == 0 else None,
        )


def _step_axis(axis: plt.Axes, record: dict[str, Any]) -> None:
    """The episode's env steps, 0 to the last, as the x axis (shared by the demo's plots)."""
    axis.set_xlim(-0.5, len(record["errors_px"]) - 0.5)
    axis.set_xlabel("iteration (env step)")


def plot_tangents(record: dict[str, Any], path: Path, features: int = 3) -> None:
    """The report's Figure 3.4: estimated and exact directional derivatives J u (px/rad)
    of the first ``features`` feature coordinates along one trajectory, u the step
    direction dq/|dq|, against the env step (as ``plot_episode_error``)."""
    estimated = np.array(record["tangents"]["estimated"])
    exact = np.array(record["tangents"]["exact"])
    shown = min(features, exact.shape[1])
    steps = tangent_steps(record)
    figure, axes = _subplots(1, shown, figsize=(4.2 * shown, 3.4), squeeze=False)
    for index, axis in enumerate(axes[0]):
        if steps is not None:
            _shade_exploration(axis, record, label=index == 0)
            axis.plot(steps, exact[:, index], "k.-", ms=3, label="exact")
            axis.plot(steps, estimated[:, index], "C0.--", ms=3, label="estimated")
            _step_axis(axis, record)
        else:  # steps unknown: number the tangents
            numbers = np.arange(1, len(exact) + 1)
            axis.plot(numbers, exact[:, index], "k.-", ms=3, label="exact")
            axis.plot(numbers, estimated[:, index], "C0.--", ms=3, label="estimated")
            axis.set_xlabel("servo iteration")
        axis.set_title(f"J u, coordinate {_coordinate_name(index)}", fontsize=9)
        axis.set_ylabel("J u (px/rad)")
        axis.grid(alpha=0.3)
    figure.suptitle(
        f"{record['suite']}, {record['controller']}, seed {record['seed']}\n"
        "J u: the image velocity along the step direction u = dq/|dq|, estimated by the "
        f"controller and exact; {shown} of the {exact.shape[1]} feature coordinates "
        "(x1, y1, x2, ... : points 1, 2, ... in the image)",
        fontsize=9,
    )
    figure.tight_layout()
    figure.legend(
        *axes[0][0].get_legend_handles_labels(),
        loc="upper left",
        bbox_to_anchor=(1.0, 0.85),
        fontsize=8,
        frameon=False,
    )
    save_figure(figure, path)


def plot_episode_error(record: dict[str, Any], path: Path) -> None:
    """RMS image error (px, log scale) against iteration for one episode, with the
    exploration steps shaded and the controller's events marked."""
    figure, axis = _subplots(figsize=(6.4, 3.6))
    errors = np.maximum(record["errors_px"], 1e-3)
    axis.semilogy(np.arange(len(errors)), errors, "C0.-", ms=3, label="RMS error")
    _shade_exploration(axis, record, label=True)
    for step, event in record.get("events", []):
        axis.axvline(step, color="C3", lw=0.8, ls=":")
        axis.annotate(event, (step, errors.max()), fontsize=7, rotation=90, va="top")
    threshold = record.get("env_kwargs", {}).get("success_px", 1.0)
    axis.axhline(threshold, color="gray", lw=0.8, ls="--", label="success threshold")
    _step_axis(axis, record)
    axis.set_ylabel("RMS image error (px)")
    outcome = "solved" if record["success"] else f"failed ({record['failure']})"
    axis.set_title(
        f"{record['suite']}, {record['controller']}, seed {record['seed']}: {outcome}", fontsize=9
    )
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    figure.tight_layout()
    save_figure(figure, path)


def save_figure(figure: plt.Figure, path: Path) -> None:
    """Write ``figure`` as a PNG at ``path`` (whole or not at all, legends and captions
    outside the axes included) and close it."""
    try:
        with atomic_path(path) as temporary:
            figure.savefig(temporary, dpi=DPI, bbox_inches="tight", pad_inches=0.1)
    finally:
        _pyplot().close(figure)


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
