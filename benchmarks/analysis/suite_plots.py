"""The report's figures of a run, a panel per suite and a line per controller: the RMS
image error against iteration, success against the iteration budget, and the share of
episodes within a threshold of the final image error (px) and of the final pose error
(mm, deg)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..records import final_px
from .plotting import Colour, iteration_axis, plot_per_suite
from .summary_rows import POSE_FIELDS, suites

if TYPE_CHECKING:
    import matplotlib.pyplot as plt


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
    plot_per_suite(records, path, draw, finish, caption, [band])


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
    plot_per_suite(records, path, draw, finish, caption)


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
    plot_per_suite(records, path, draw, finish, caption)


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
    for suite in suites(records):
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
    plot_per_suite(relabelled, path, draw, finish, caption, columns=2)
