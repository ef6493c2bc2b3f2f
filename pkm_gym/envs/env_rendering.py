"""The single env's frames: video frames for people (``render``) and the task camera's
clean frame that image features are detected in (``camera_frame``)."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np

from pkm_gym.envs.scene_render import SceneRenderer


class EnvRendering:
    """The part of ``PKMEnv`` that renders, through its ``SceneRenderer``."""

    # What it reads of the env (``PKMEnv.__init__`` and ``reset`` set them):
    render_mode: str | None
    render_camera: str
    render_overlay: bool
    frames: SceneRenderer
    data: mujoco.MjData
    features_px: np.ndarray
    goal_px: np.ndarray
    _goal_data: mujoco.MjData

    def render(self) -> np.ndarray | None:
        """RGB frame from the task camera (or ``render_camera="scene"``) with the blue goal
        ghost and, with ``render_overlay``, current (circles) and goal (crosses)
        features; the task camera's frame without them: ``camera_frame``."""
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None")
            return None
        overlay = self.render_overlay and self.render_camera == "task"
        return self.frames.video_frame(
            self.data,
            self._goal_data,
            scene=self.render_camera == "scene",
            features_px=self.features_px.reshape(-1, 2) if overlay else None,
            goal_px=self.goal_px.reshape(-1, 2) if overlay else None,
        )

    def camera_frame(self, at_goal: bool = False) -> np.ndarray:
        """RGB uint8 frame (H, W, 3) of what the task camera sees now (``at_goal``: with
        the arm at the task's goal): no goal ghost, no overlay, flat colours without
        shadows. It is the frame the image features are detected in and what
        ``image_obs=True`` observes, so a goal frame serves as ``pkm-gym servo --goal``.
        Any ``render_mode``."""
        return self._feature_frame(self._goal_data if at_goal else self.data)

    def _feature_frame(self, data: mujoco.MjData) -> np.ndarray:
        return self.frames.feature_frame(data)

    def close(self) -> None:
        self.frames.close()
