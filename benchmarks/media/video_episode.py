"""Episode videos: the task camera (goal ghost, current and goal features drawn) beside
the scene camera (cropped to the arm), each panel titled, with one status line below
them: controller, iteration, phase, RMS image error and, where the env gives privileged
info, the pose error behind it."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from pkm_gym import controllers
from pkm_gym.camera import PinholeCamera
from pkm_gym.files.video import crop, paced, side_by_side, strip, titled, write_video
from pkm_gym.overlay import draw_features
from pkm_gym.registry import SCENE_CAMERA

from ..harness.episode import Episode
from ..harness.suites import Suite

TASK_TITLE = "task camera (what the controller sees)"
SCENE_TITLE = "scene camera"
LEGEND = "circles: features now, crosses: goal features, blue: the arm at the goal"
CROP_MARGIN = 0.15  # the scene crop reaches this fraction of the arm's extent beyond it
CROP_SMALLEST = 0.6  # and is at least this fraction of the scene frame wide (sharpness)


def _arm_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the geoms of the arm: the bodies under the root of the first joint's body."""
    root = model.body_rootid[model.jnt_bodyid[0]]
    bodies = np.flatnonzero(model.body_rootid == root)
    return np.flatnonzero(np.isin(model.geom_bodyid, bodies))


def _project(
    model: mujoco.MjModel, data: mujoco.MjData, points: np.ndarray, size: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel positions (n, 2) of world ``points`` (n, 3) in the scene camera of a
    ``size`` = (width, height) frame, and the px per metre at each point's depth."""
    camera = PinholeCamera.from_mujoco(model, data, SCENE_CAMERA, *size)
    local = camera.to_camera(points)
    local[:, 2] = np.maximum(local[:, 2], 1e-6)  # depth, m
    return camera.project_camera_points(local), camera.f / local[:, 2]


def scene_box(base: Any, size: tuple[int, int]) -> tuple[int, int, int, int]:
    """The part (left, top, right, bottom px) of the scene camera's ``size`` frame that
    holds the arm at its start and at its goal with a margin, in the frame's aspect."""
    model = base.model
    geoms = _arm_geoms(model)
    corners = []
    for data in (base.data, base._goal_data):
        centres, scale = _project(model, data, data.geom_xpos[geoms], size)
        reach = (scale * model.geom_rbound[geoms])[:, None]
        corners += [centres - reach, centres + reach]
    points = np.vstack(corners)
    low, high = points.min(axis=0), points.max(axis=0)
    width, height = size
    centre = (low + high) / 2
    extent = (high - low) * (1 + 2 * CROP_MARGIN)
    box_width = max(extent[0], extent[1] * width / height, CROP_SMALLEST * width)
    box_width = min(box_width, width)
    box_height = box_width * height / width
    left = float(np.clip(centre[0] - box_width / 2, 0, width - box_width))
    top = float(np.clip(centre[1] - box_height / 2, 0, height - box_height))
    return (
        round(left),
        round(top),
        round(left + box_width),
        round(top + box_height),
    )


class EpisodeFrames:
    """Video frames of one episode's env: the two titled panels over the status lines."""

    def __init__(self, env: gym.Env) -> None:
        self.env = env
        self.box: tuple[int, int, int, int] | None = None

    def _render(self, camera: str, overlay: bool) -> np.ndarray:
        base = self.env.unwrapped
        kept = base.render_camera, base.render_overlay
        base.render_camera, base.render_overlay = camera, overlay
        try:
            return base.render()
        finally:
            base.render_camera, base.render_overlay = kept

    def frame(self, status: str) -> np.ndarray:
        """The frame of the env's present state with ``status`` written below."""
        base = self.env.unwrapped
        task = self._render("task", overlay=False)
        task = draw_features(
            task, base.features_px.reshape(-1, 2), base.goal_px.reshape(-1, 2), label=False
        )
        scene = self._render("scene", overlay=False)
        if self.box is None:  # the start and goal are known from the first frame on
            self.box = scene_box(base, (scene.shape[1], scene.shape[0]))
        panels = side_by_side(titled(task, TASK_TITLE), titled(crop(scene, self.box), SCENE_TITLE))
        return np.vstack([panels, strip(panels.shape[1], [status, LEGEND])])


def pose_text(position_mm: float, orientation_deg: float) -> str:
    """A pose error as the status line and the demo write it: ``"98.7 mm, 4.41 deg"``."""
    return f"{position_mm:.1f} mm, {orientation_deg:.2f} deg"


def status_line(
    controller: str,
    iteration: int,
    phase: str,
    rms_px: float,
    pose_error: np.ndarray | None = None,
) -> str:
    """What the status strip says at one frame; with ``pose_error`` (the env's
    ``privileged_pose_error``: m, rad) also the hand's pose error from its goal pose
    (eye-in-hand: the wrist camera's), in mm and deg."""
    line = f"{controller}   iteration {iteration}   phase {phase}   RMS image error {rms_px:.2f} px"
    if pose_error is None:
        return line
    return f"{line}, pose error {pose_text(1000.0 * pose_error[0], np.degrees(pose_error[1]))}"


def _frames(episode: Episode, spec: str) -> Iterator[np.ndarray]:
    frames = EpisodeFrames(episode.env)
    for iteration, info in enumerate(episode.steps()):
        pose_error = info.get("privileged_pose_error")
        line = status_line(spec, iteration, episode.controller.phase, info["rms_px"], pose_error)
        yield frames.frame(line)


def record_video(
    suite: Suite, spec: str, seed: int, path: str | Path, fps: float | None = None
) -> dict[str, Any]:
    """Run one episode of controller ``spec`` on ``suite``'s env with ``seed``, writing
    its video to ``path`` (.mp4 or .gif) as it goes; returns the episode record, with
    ``video``: its frame rate, and the frames the file holds and how long it plays (s;
    a GIF stores a held frame once). At ``fps`` frames per second,
    or, with None, the env's, slowed for a short episode; the first and last frames are
    held so that the video lasts at least ``pkm_gym.files.video.MIN_SECONDS``."""
    env = suite.make_env(render_mode="rgb_array")
    try:
        controller = controllers.make(spec, env)
        episode = Episode(env, controller, seed, keep_tangents=True)
        natural = env.metadata.get("render_fps", 10)
        rate, frames = paced(_frames(episode, spec), fps, natural)
        written = write_video(frames, path, rate)
        video = {"fps": rate, "frames": written.frames, "seconds": written.seconds}
        return {
            "suite": suite.label,
            "controller": spec,
            "seed": seed,
            **episode.record(),
            "video": video,
        }
    finally:
        env.close()
