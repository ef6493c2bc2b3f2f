"""Figure 3.2: a 2-DOF positioning trajectory of the PKM controller drawn on the cost
surface |s_f - s| over (J1, J2), and how often that cost leads the controller to the goal."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

from pkm_gym import controllers

from ..analysis.plotting import save_figure
from ..harness.episode import Episode
from .common import (
    FIXED_CAMERA_ENV,
    TWO_DOF_FIXED_CAMERA,
    FigureCheck,
    Sampling,
)
from .maps import PointMap

FILE = "fig_3_2.png"
CONTROLLER = "pkm"
GOAL_RADIUS = 1.0  # rad: local tasks, start within this of the goal in every joint
DRAWN_SEED = 0
SUCCESS_RATE_LIMIT = 0.9  # "performs well": at least this fraction of tasks solved
# The 2-DOF arm; privileged info carries the joint path (q, goal q) for the drawing.
TRACKED = {**TWO_DOF_FIXED_CAMERA, "privileged_info": True}


@dataclass(frozen=True)
class Trajectory:
    """One seeded task: joint path (steps + 1, 2) rad, goal (2,) rad and goal image (px),
    the task's joint box (low, high) rad, and the episode record."""

    path: np.ndarray
    goal_q: np.ndarray
    goal_px: np.ndarray
    box: tuple[np.ndarray, np.ndarray]
    record: dict


def _run_trajectory(env: gym.Env, seed: int) -> Trajectory:
    controller = controllers.make(CONTROLLER, env)
    episode = Episode(env, controller, seed)
    path = np.array([info["privileged_q"] for info in episode.steps()])
    goal_q = np.asarray(episode.info["privileged_q_goal"])
    base = env.unwrapped
    low = np.maximum(base.q_low[:2], goal_q - GOAL_RADIUS)
    high = np.minimum(base.q_high[:2], goal_q + GOAL_RADIUS)
    return Trajectory(path, goal_q, episode.info["goal_px"][0], (low, high), episode.record())


def _cost_grid(env: gym.Env, goal_px: np.ndarray, j1: np.ndarray, j2: np.ndarray) -> np.ndarray:
    """|s_f - s| (px) over the (J1, J2) grid (rad)."""
    pixels = PointMap(env).grid(j1, j2).pixels
    return np.linalg.norm(pixels - goal_px, axis=-1)


def _at_limit(env: gym.Env, q: np.ndarray) -> bool:
    """Whether a joint of ``q`` (rad, controlled joints) sits at its limit."""
    base = env.unwrapped
    low, high = base.q_low[base.active], base.q_high[base.active]
    return bool(np.any(np.isclose(q, low, atol=1e-6) | np.isclose(q, high, atol=1e-6)))


def _score(env: gym.Env, seed: int) -> tuple[bool, int, bool]:
    """Success, iterations, and whether the episode ended with a joint at its limit."""
    episode = Episode(env, controllers.make(CONTROLLER, env), seed)
    for _ in episode.steps():
        pass
    record = episode.record()
    return record["success"], record["iterations"], _at_limit(env, episode.info["privileged_q"])


def _success_check(radius: float | None, sampling: Sampling) -> FigureCheck:
    """Success of the controller on ``positioning_seeds`` seeded 2-DOF tasks whose start
    lies within ``radius`` rad of the goal in every joint (None: anywhere in the ranges)."""
    with gym.make(FIXED_CAMERA_ENV, start_within_rad=radius, **TRACKED) as env:
        scores = [_score(env, seed) for seed in range(sampling.positioning_seeds)]
        success_px = env.unwrapped.success_px
    rate = float(np.mean([success for success, _, _ in scores]))
    solved = [iterations for success, iterations, _ in scores if success]
    median = float(np.median(solved)) if solved else float("nan")
    failed = [at_limit for success, _, at_limit in scores if not success]
    tasks = (
        f"tasks whose start lies within {radius:g} rad of the goal in each joint"
        if radius
        else "tasks with start and goal anywhere in the joint ranges"
    )
    limits = f"; {sum(failed)} of {len(failed)} failures end with a joint at its limit"
    return FigureCheck(
        "Figure 3.2",
        FILE,
        'Section 3.2.1: "For positioning tasks, a simple cost function that measures the '
        "Euclidean distance |s_f - s| between the current and goal image feature "
        f'vectors performs well." Here on {tasks}; counted as holding at >= '
        f"{SUCCESS_RATE_LIMIT:.0%} solved.",
        f"{CONTROLLER} controller (default law), seeds 0-{sampling.positioning_seeds - 1}: "
        f"{rate:.0%} solved (RMS error <= {success_px:g} px), median {median:g} iterations"
        + (limits if failed else ""),
        rate >= SUCCESS_RATE_LIMIT,
        {
            "success_rate": rate,
            "median_iterations": median,
            "failures_at_limit": float(sum(failed)),
        },
    )


def _plot(trajectory: Trajectory, env: gym.Env, sampling: Sampling, path: Path) -> None:
    base = env.unwrapped
    low, high = trajectory.box
    j1 = np.linspace(low[0], high[0], sampling.cost_samples)
    j2 = np.linspace(low[1], high[1], sampling.cost_samples)
    cost = _cost_grid(env, trajectory.goal_px, j1, j2)
    path_cost = trajectory.record["errors_px"]
    full_j1 = np.linspace(base.q_low[0], base.q_high[0], sampling.cost_samples)
    full_j2 = np.linspace(base.q_low[1], base.q_high[1], sampling.cost_samples)
    full_cost = _cost_grid(env, trajectory.goal_px, full_j1, full_j2)
    figure = plt.figure(figsize=(13, 5.4))
    surface = figure.add_subplot(1, 2, 1, projection="3d")
    grid_j2, grid_j1 = np.meshgrid(np.degrees(j2), np.degrees(j1))
    surface.plot_surface(grid_j1, grid_j2, cost, cmap="viridis", alpha=0.75, linewidth=0)
    path_deg = np.degrees(trajectory.path)
    surface.plot(path_deg[:, 0], path_deg[:, 1], path_cost, "r.-", lw=1.5, ms=4, zorder=5)
    surface.set_xlabel("J1 (deg)")
    surface.set_ylabel("J2 (deg)")
    surface.set_zlabel("cost |s_f - s| (px)")
    surface.view_init(elev=35, azim=-125)
    surface.set_title("cost surface over the task's joint box, trajectory (red)", fontsize=9)
    contour = figure.add_subplot(1, 2, 2)
    levels = contour.contourf(
        np.degrees(full_j2), np.degrees(full_j1), full_cost, 20, cmap="viridis"
    )
    figure.colorbar(levels, ax=contour, label="cost |s_f - s| (px)")
    contour.plot(path_deg[:, 1], path_deg[:, 0], "r.-", lw=1.2, ms=3, label="trajectory")
    contour.plot(*path_deg[0, ::-1], "wo", mec="k", ms=7, label="start")
    contour.plot(*np.degrees(trajectory.goal_q[::-1]), "w*", mec="k", ms=12, label="goal")
    box = np.degrees([low[1], low[0], high[1] - low[1], high[0] - low[0]])
    contour.add_patch(plt.Rectangle(box[:2], box[2], box[3], fill=False, ec="w", ls="--"))
    contour.set_xlabel("J2 (deg)")
    contour.set_ylabel("J1 (deg)")
    contour.set_title("the same cost over the joint ranges (dashed: task box)", fontsize=9)
    contour.legend(fontsize=8, loc="lower left")
    outcome = "solved" if trajectory.record["success"] else "not solved"
    figure.suptitle(
        f"Figure 3.2: 2-DOF positioning, fixed camera, {CONTROLLER} controller, seed "
        f"{DRAWN_SEED}: {outcome} in {trajectory.record['iterations']} iterations",
        fontsize=10,
    )
    figure.tight_layout()
    save_figure(figure, path)


def figure_3_2(out_dir: Path, sampling: Sampling) -> list[FigureCheck]:
    """Draw one seeded local 2-DOF task on its cost surface; score local and global tasks."""
    with gym.make(FIXED_CAMERA_ENV, start_within_rad=GOAL_RADIUS, **TRACKED) as env:
        trajectory = _run_trajectory(env, DRAWN_SEED)
        _plot(trajectory, env, sampling, out_dir / FILE)
    return [_success_check(GOAL_RADIUS, sampling), _success_check(None, sampling)]
