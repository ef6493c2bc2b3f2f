"""The report's figures of one episode: the Jacobian tracking of report Figure 3.4
(estimated and exact J u along a trajectory) and the RMS image error against the env
step, the exploration steps shaded on both."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .plotting import save_figure, subplots

if TYPE_CHECKING:
    import matplotlib.pyplot as plt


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
    """Shade the steps ``record`` spent exploring on ``axis`` (one legend entry, with
    ``label``)."""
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
    figure, axes = subplots(1, shown, figsize=(4.2 * shown, 3.4), squeeze=False)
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
    figure, axis = subplots(figsize=(6.4, 3.6))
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
