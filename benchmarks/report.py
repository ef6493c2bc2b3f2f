"""Summaries and plots of benchmark episode records: a row per suite x controller, and
the error, success-vs-budget, success-vs-threshold (final-step precision) and
Jacobian-tracking (report Figure 3.4) figures."""

from __future__ import annotations

import csv
import io
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pkm_gym.atomic_files import atomic_path, write_text_atomic  # noqa: E402

#: Final-step error thresholds (px) of the precision columns and their plot.
THRESHOLDS_PX = (1.0, 2.0, 5.0, 10.0)
#: A controller's colour in the plots: RGBA.
Colour = tuple[float, float, float, float]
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
    "failures",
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
    left out; None if none has one."""
    values = [e[key] for e in episodes if e[key] is not None]
    return float(reduce(values)) if values else None


def _final_px(episode: dict[str, Any]) -> float | None:
    """The error (px) at the episode's last step, None for a crashed worker's."""
    errors = episode.get("errors_px")
    return float(errors[-1]) if errors else episode.get("final_px")


def precision(episodes: list[dict[str, Any]]) -> dict[str, float | None]:
    """Fraction of ``episodes`` whose final-step error is within each of ``THRESHOLDS_PX``
    (``final_at_<t>px``), fraction that ever came within the env's ``success_px``
    (``reached_success_px``, first contact), and the median and p90 final error (px).
    Crashed episodes (no errors) count as misses and are left out of the error figures."""
    finals = [_final_px(e) for e in episodes]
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


def summarise(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (suite, controller), in first-seen order. Iteration statistics are
    over the successful episodes (failed ones run to the step limit or stop early)."""
    rows = []
    for (suite, controller), episodes in _groups(records).items():
        solved = [e["iterations"] for e in episodes if e["success"]]
        cosines = [c for e in episodes for c in (e["jacobian_cosines"] or []) if c is not None]
        failures = Counter(e["failure"] for e in episodes if e["failure"])
        rows.append(
            {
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
                "failures": ", ".join(f"{k} {v}" for k, v in sorted(failures.items())),
            }
        )
    return rows


def _cell(value: Any, key: str) -> str:
    if value is None:
        return "-"
    if key == "success_rate" or key == "reached_success_px" or key.startswith("final_at_"):
        return f"{100 * value:.0f}%"
    if isinstance(value, float):
        return f"{value:.3g}" if key != "median_iterations" else f"{value:g}"
    return str(value)


def summary_csv(rows: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, COLUMNS)
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def summary_markdown(rows: list[dict[str, Any]]) -> str:
    headers = [
        "suite",
        "controller",
        "n",
        "success",
        "median iters",
        "p90 iters",
        "ever <= success px",
        *(f"final <= {t:g} px" for t in THRESHOLDS_PX),
        "median final px",
        "p90 final px",
        "median path rad",
        "median cos(J u)",
        "ms/step",
        "failures",
    ]
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for row in rows:
        lines.append("| " + " | ".join(_cell(row[key], key) for key in COLUMNS) + " |")
    return "\n".join(lines) + "\n"


def _suites(records: list[dict[str, Any]]) -> list[str]:
    return list(dict.fromkeys(record["suite"] for record in records))


def _controllers(records: list[dict[str, Any]]) -> list[str]:
    return list(dict.fromkeys(record["controller"] for record in records))


def _grid(count: int) -> tuple[plt.Figure, np.ndarray]:
    columns = min(count, 3)
    rows = -(-count // columns)
    figure, axes = plt.subplots(rows, columns, figsize=(5 * columns, 3.6 * rows), squeeze=False)
    for axis in axes.ravel()[count:]:
        axis.set_visible(False)
    return figure, axes.ravel()


def _plot_per_suite(
    records: list[dict[str, Any]],
    path: Path,
    draw: Callable[[plt.Axes, list[dict[str, Any]], Colour, str], None],
    finish: Callable[[plt.Axes, str], None],
) -> None:
    """A panel per suite: ``draw(axis, episodes, colour, controller)`` for each controller
    that ran on it (a colour of its own, up to 20), then ``finish(axis, suite)``; the
    legend goes on the first panel."""
    suites, names = _suites(records), _controllers(records)
    figure, axes = _grid(len(suites))
    groups = _groups(records)
    palette = plt.get_cmap("tab10" if len(names) <= 10 else "tab20")  # tab10: the C0-C9 cycle
    for axis, suite in zip(axes, suites, strict=False):
        for colour, name in enumerate(names):
            episodes = groups.get((suite, name))
            if episodes:
                draw(axis, episodes, palette(colour % palette.N), name)
        finish(axis, suite)
        axis.set_title(suite, fontsize=9)
        axis.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    figure.tight_layout()
    save_figure(figure, path)


def plot_error_vs_iteration(records: list[dict[str, Any]], path: Path) -> None:
    """Median RMS error (px) against iteration, quartiles shaded, per controller; an
    episode that has ended keeps its final error."""

    def draw(axis: plt.Axes, episodes: list[dict[str, Any]], colour: Colour, name: str) -> None:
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
        axis.plot(steps, mid, color=colour, label=name)
        axis.fill_between(steps, low, high, color=colour, alpha=0.2)

    def finish(axis: plt.Axes, suite: str) -> None:
        axis.set_yscale("log")
        threshold = next(r for r in records if r["suite"] == suite)["env_kwargs"].get(
            "success_px", 1.0
        )
        axis.axhline(threshold, color="gray", lw=0.8, ls="--", label="success")
        axis.set_xlabel("iteration (env steps)")
        axis.set_ylabel("RMS image error (px)")

    _plot_per_suite(records, path, draw, finish)


def plot_success_vs_budget(records: list[dict[str, Any]], path: Path) -> None:
    """Fraction of episodes solved within an iteration budget, per controller."""

    def draw(axis: plt.Axes, episodes: list[dict[str, Any]], colour: Colour, name: str) -> None:
        budgets = np.arange(0, max(e["iterations"] for e in episodes) + 1)
        solved = np.array([e["iterations"] if e["success"] else np.inf for e in episodes])
        rate = [(solved <= b).mean() for b in budgets]
        axis.step(budgets, rate, where="post", color=colour, label=name)

    def finish(axis: plt.Axes, suite: str) -> None:
        axis.set_ylim(0, 1.02)
        axis.set_xlabel("iteration budget (env steps)")
        axis.set_ylabel("success rate")

    _plot_per_suite(records, path, draw, finish)


def plot_success_vs_threshold(records: list[dict[str, Any]], path: Path) -> None:
    """Fraction of episodes whose final-step error is within a threshold (px, log
    scale), per controller; the env's success threshold dashed."""
    thresholds = np.logspace(-2, 2.5, 200)

    def draw(axis: plt.Axes, episodes: list[dict[str, Any]], colour: Colour, name: str) -> None:
        finals = np.array([f for f in map(_final_px, episodes) if f is not None], dtype=float)
        rate = [(finals <= t).sum() / len(episodes) for t in thresholds]
        axis.step(thresholds, rate, where="post", color=colour, label=name)

    def finish(axis: plt.Axes, suite: str) -> None:
        axis.set_xscale("log")
        axis.set_ylim(0, 1.02)
        threshold = next(r for r in records if r["suite"] == suite)["env_kwargs"].get(
            "success_px", 1.0
        )
        axis.axvline(threshold, color="gray", lw=0.8, ls="--")
        axis.set_xlabel("threshold on the final RMS image error (px)")
        axis.set_ylabel("fraction of episodes within it")

    _plot_per_suite(records, path, draw, finish)


def tangent_record(records: list[dict[str, Any]], controller: str = "pkm") -> dict | None:
    """The first episode of ``controller`` (spec name) that kept its tangents."""
    for record in records:
        if record["controller"].split("[")[0] == controller and "tangents" in record:
            return record
    return None


def plot_tangents(record: dict[str, Any], path: Path, features: int = 3) -> None:
    """The report's Figure 3.4: estimated and exact directional derivatives
    dx1/du, dy1/du, dx2/du (px/rad) along one trajectory."""
    estimated = np.array(record["tangents"]["estimated"])
    exact = np.array(record["tangents"]["exact"])
    names = ["dx1/du", "dy1/du", "dx2/du", "dy2/du"]
    figure, axes = plt.subplots(1, features, figsize=(4.2 * features, 3.2), squeeze=False)
    steps = np.arange(1, len(exact) + 1)
    for index, axis in enumerate(axes[0]):
        axis.plot(steps, exact[:, index], "k-", label="exact")
        axis.plot(steps, estimated[:, index], "C0--", label="estimated")
        axis.set_title(names[index])
        axis.set_xlabel("servo iteration")
        axis.set_ylabel("slope (px/rad)")
        axis.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    figure.suptitle(f"{record['suite']}, {record['controller']}, seed {record['seed']}", fontsize=9)
    figure.tight_layout()
    save_figure(figure, path)


def plot_episode_error(record: dict[str, Any], path: Path) -> None:
    """RMS image error (px, log scale) against iteration for one episode, with the
    exploration steps shaded and the controller's events marked."""
    figure, axis = plt.subplots(figsize=(6.4, 3.6))
    errors = np.maximum(record["errors_px"], 1e-3)
    axis.semilogy(np.arange(len(errors)), errors, "C0.-", ms=3, label="RMS error")
    exploring = [i for i, phase in enumerate(record.get("phases", [])) if phase == "explore"]
    for index, step in enumerate(exploring):
        axis.axvspan(
            step,
            step + 1,
            color="C1",
            alpha=0.15,
            lw=0,
            label="exploration" if index == 0 else None,
        )
    for step, event in record.get("events", []):
        axis.axvline(step, color="C3", lw=0.8, ls=":")
        axis.annotate(event, (step, errors.max()), fontsize=7, rotation=90, va="top")
    threshold = record.get("env_kwargs", {}).get("success_px", 1.0)
    axis.axhline(threshold, color="gray", lw=0.8, ls="--", label="success threshold")
    axis.set_xlabel("iteration (env steps)")
    axis.set_ylabel("RMS image error (px)")
    outcome = "solved" if record["success"] else f"failed ({record['failure']})"
    axis.set_title(
        f"{record['suite']}, {record['controller']}, seed {record['seed']}: {outcome}", fontsize=9
    )
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    figure.tight_layout()
    save_figure(figure, path)


def save_figure(figure: plt.Figure, path: Path) -> None:
    """Write ``figure`` as a PNG at ``path`` (whole or not at all) and close it."""
    try:
        with atomic_path(path) as temporary:
            figure.savefig(temporary, dpi=110)
    finally:
        plt.close(figure)


#: What ``write_report`` writes.
REPORT_FILES = (
    "summary.csv",
    "summary.md",
    "error_vs_iteration.png",
    "success_vs_budget.png",
    "jacobian_tracking.png",
    "success_vs_threshold.png",
)


def write_report(records: list[dict[str, Any]], out_dir: Path) -> list[dict[str, Any]]:
    """summary.csv, summary.md and the plots (``REPORT_FILES``) into ``out_dir``;
    returns the rows."""
    rows = summarise(records)
    summary_csv_name, summary_md_name, errors_png, success_png, tangents_png, threshold_png = (
        REPORT_FILES
    )
    write_text_atomic(out_dir / summary_csv_name, summary_csv(rows))
    write_text_atomic(out_dir / summary_md_name, summary_markdown(rows))
    plot_error_vs_iteration(records, out_dir / errors_png)
    plot_success_vs_budget(records, out_dir / success_png)
    plot_success_vs_threshold(records, out_dir / threshold_png)
    record = tangent_record(records)
    if record is not None:
        plot_tangents(record, out_dir / tangents_png)
    return rows
