"""Frames of an env's scene: feature frames for detection and video frames for people."""

from __future__ import annotations

import mujoco
import numpy as np

from pkm_gym.overlay import add_ghost, draw_features
from pkm_gym.registry import SCENE_CAMERA
from pkm_gym.rendering import open_renderer, render_frame, scene_option, set_render_quality


class SceneRenderer:
    """One offscreen renderer, opened on first use, for the task camera's feature frames
    (flat colours: no shadows, no multisampling) and for video frames of the task or the
    scene camera (shadows, the goal ghost, feature overlays)."""

    def __init__(
        self, model: mujoco.MjModel, image_size: tuple[int, int], task_camera: str, hidden
    ) -> None:
        self.model, self.image_size = model, image_size
        self.task_camera, self.hidden_groups = task_camera, tuple(hidden)
        self._renderer: mujoco.Renderer | None = None

    def _get(self) -> mujoco.Renderer:
        if self._renderer is None:
            # Multisampling is fixed when the GL buffer is made: none, so feature frames
            # keep flat marker colours (and cost a few ms); shadows switch per frame.
            set_render_quality(self.model, video=False)
            self._renderer = open_renderer(self.model, *self.image_size)
        return self._renderer

    def feature_frame(self, data: mujoco.MjData) -> np.ndarray:
        """RGB uint8 frame (H, W, 3) of the task camera for feature detection."""
        renderer = self._get()
        set_render_quality(self.model, video=False)
        return render_frame(renderer, data, self.task_camera, self.hidden_groups)

    def video_frame(
        self,
        data: mujoco.MjData,
        goal_data: mujoco.MjData,
        scene: bool,
        features_px: np.ndarray | None,
        goal_px: np.ndarray | None,
    ) -> np.ndarray:
        """RGB frame from the task camera (or the scene camera) with the blue goal ghost
        and, given pixel features (k, 2), current (circles) and goal (crosses) features."""
        renderer = self._get()
        set_render_quality(self.model, video=True)
        option = scene_option(self.hidden_groups)
        camera = SCENE_CAMERA if scene else self.task_camera
        renderer.update_scene(data, camera=camera, scene_option=option)
        add_ghost(self.model, goal_data, option, renderer.scene)
        frame = renderer.render()
        if features_px is not None and goal_px is not None:
            frame = draw_features(frame, features_px, goal_px)
        return frame

    def close(self) -> None:
        """Free the GL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
