"""Episode videos: the task camera (goal ghost, current and goal features drawn) beside
the scene camera, with the frame number, image error and controller phase written on."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from pkm_gym.benchmarks.episode import Episode, make_controller
from pkm_gym.benchmarks.suites import Suite

from pkm_gym.video import annotate, side_by_side, write_video


def render_views(env: gym.Env, scene_lines: list[str]) -> np.ndarray:
    """Task-camera frame (with its own RMS error line) beside the scene-camera frame
    with ``scene_lines`` written in its corner (RGB uint8)."""
    base = env.unwrapped
    task = base.render()
    kept = base.render_camera
    base.render_camera = "scene"
    try:
        scene = base.render()
    finally:
        base.render_camera = kept
    return side_by_side(task, annotate(scene, scene_lines))


def _frames(episode: Episode) -> Iterator[np.ndarray]:
    for frame_number, info in enumerate(episode.steps()):
        lines = [
            f"frame {frame_number}",
            f"error {info['rms_px']:.2f} px",
            f"phase {episode.controller.phase}",
        ]
        yield render_views(episode.env, lines)


def record_video(
    suite: Suite, spec: str, seed: int, path: str | Path, fps: float | None = None
) -> dict[str, Any]:
    """Run one episode of controller ``spec`` on ``suite``'s env with ``seed``, writing
    its video to ``path`` (.mp4 or .gif) as it goes; returns the episode record."""
    env = suite.make_env(render_mode="rgb_array")
    try:
        controller = make_controller(spec, env)
        episode = Episode(env, controller, seed, keep_tangents=True)
        rate = fps or env.metadata.get("render_fps", 10)
        write_video(_frames(episode), path, rate)
        return {"suite": suite.label, "controller": spec, "seed": seed, **episode.record()}
    finally:
        env.close()
