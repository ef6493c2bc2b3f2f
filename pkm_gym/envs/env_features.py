"""The single env's measurement: the image features (px) of the tracked points, projected
(model features) or detected in the task camera's frame (image features), with pixel
noise and the image bounds; and the privileged exact Jacobian and pose error."""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from pkm_gym.envs.occlusion import LostCounter, detect_tracked, partial_features
from pkm_gym.envs.options import EnvOptions
from pkm_gym.envs.pose_error import PoseFrame
from pkm_gym.kinematics import Robot
from pkm_gym.registry import View
from pkm_gym.sensor import Sensor, TrackedPoints


class EnvFeatures:
    """The part of ``PKMEnv`` that measures: its sensor, and the features of a MuJoCo
    data (the episode's, the goal's or scratch) at the poses it holds."""

    # What it reads of the env (``PKMEnv.__init__`` and ``reset`` set them):
    options: EnvOptions
    robot: Robot
    view: View
    model: mujoco.MjModel
    data: mujoco.MjData
    sensor: Sensor
    np_random: np.random.Generator
    n_features: int
    active: np.ndarray
    features_px: np.ndarray
    _points: TrackedPoints
    _pose_frame: PoseFrame
    _lost: LostCounter
    _model_step: bool
    _tracking: bool
    _corner: tuple[float, float]
    _all_visible: np.ndarray
    _feature_frame: Callable[[mujoco.MjData], np.ndarray]  # EnvRendering's

    def _make_sensor(self) -> Sensor:
        """The sensor of the model's camera as it is now (focal length, hand-eye pose)."""
        o = self.options
        return Sensor(self.robot, self.model, self.view, self._points, o.image_size, o.pixel_noise)

    def _set_q(self, data: mujoco.MjData, q: np.ndarray) -> None:
        data.qpos[:] = q
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_camlight(self.model, data)

    def _model_features(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Projected pixels (k, 2) and depths (k,) of the tracked sites (the reference:
        ``PinholeCamera.project``)."""
        return self.sensor.project_reference(data)

    def _project_sites(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The same numbers as ``_model_features`` with a few numpy calls."""
        return self.sensor.project_data(data)

    def _features(self, data: mujoco.MjData) -> tuple[list[float], np.ndarray, str | None]:
        """Pixel features (2k floats, px), visibility (k,; ``_all_visible`` when every
        point is inside the image), and a failure reason or None."""
        pixels = self.sensor.pixels_data(data) if self._model_step else None
        if pixels is None:  # image features, or a point behind the camera
            projected, depths = self.sensor.project_data(data)
            if depths.min() <= 0:
                return np.nan_to_num(projected.ravel()).tolist(), depths > 0, "behind_camera"
            if not self._model_step:
                detected = self._detect(data, projected)
                if isinstance(detected, tuple):
                    return detected
                pixels = detected
        pixels = self.sensor.add_noise_flat(pixels, self.np_random)
        width, height = self._corner
        for i in range(0, self.n_features, 2):
            if not (0.0 <= pixels[i] <= width and 0.0 <= pixels[i + 1] <= height):
                points = np.array(pixels).reshape(-1, 2)
                inside = ((points >= 0.0) & (points <= self.sensor.image_corner)).all(axis=1)
                return pixels, inside, "left_image"
        return pixels, self._all_visible, None  # all inside: the common case

    def _detect(
        self, data: mujoco.MjData, projected: np.ndarray
    ) -> list[float] | tuple[list[float], np.ndarray, str | None]:
        """Image features: the markers' centroids in ``data``'s frame (2k floats, px,
        before noise), or, when some were not detected, ``_features``'s answer."""
        tracking = data is self.data and self._tracking
        previous = self.features_px.reshape(-1, 2) if tracking else None
        frame, lost = self._feature_frame(data), self._lost.steps > 0
        found = detect_tracked(frame, previous, lost, self.sensor.colours)
        if not found.visible.all():
            if self.options.on_lost == "continue" and data is self.data:
                pixels, visible, failure = partial_features(
                    self.sensor, found, projected, previous, self.np_random
                )
                return pixels.tolist(), visible, failure
            kept = np.where(found.visible[:, None], found.centroids, projected)
            return kept.ravel().tolist(), found.visible, "features_lost"
        return found.centroids.ravel().tolist()

    def feature_jacobian(self, q: np.ndarray | None = None) -> np.ndarray:
        """Privileged: exact Jacobian (2k, n_joints), px/rad, of the model features with
        respect to the controlled joints at ``q`` (rad, all joints; default: the
        current q, from the poses MuJoCo holds); see ``Sensor.jacobian``."""
        if q is None:
            return self.sensor.jacobian_data(self.data)[:, self.active]
        return self.sensor.jacobian(np.asarray(q, dtype=float), self.data)[:, self.active]

    def pose_error_between(self, q: np.ndarray, q_goal: np.ndarray) -> np.ndarray:
        """Privileged: ``privileged_pose_error`` (position m, rotation angle rad) of the
        hand, eye-in-hand the wrist camera, at ``q`` from its pose at ``q_goal`` (rad,
        all joints), computed on scratch data: the episode is not touched."""
        now, goal = mujoco.MjData(self.model), mujoco.MjData(self.model)
        for data, angles in ((now, q), (goal, q_goal)):
            data.qpos[:] = angles
            mujoco.mj_kinematics(self.model, data)
            mujoco.mj_camlight(self.model, data)
        return self._pose_frame.error(now, goal)
