"""The vector env's measurement: every arm's pixel features (px), visibility and failure
at its joint angles, as the single env measures model features (compiled loops or
numpy, the same draws of pixel noise), and the privileged exact quantities of the batch."""

from __future__ import annotations

from typing import Any

import numpy as np

from pkm_gym.compiled.step import StepKernels
from pkm_gym.envs.camera.camera_pose import CameraPose
from pkm_gym.envs.options import EnvOptions
from pkm_gym.envs.pose_error import chain_pose
from pkm_gym.sensor import Sensor

#: Failure reasons by code: none, behind the camera, left the image.
FAILURES = np.array([None, "behind_camera", "left_image"], dtype=object)


class VectorMeasurement:
    """The part of ``PKMVectorEnv`` that measures the arms."""

    # What it reads of the env (``PKMVectorEnv.__init__``, ``reset`` and ``step`` set them):
    sensor: Sensor
    num_envs: int
    n_joints: int
    n_points: int
    q: np.ndarray
    q_goal: np.ndarray
    features_px: np.ndarray
    options: EnvOptions
    _kernels: StepKernels | None
    _rng: np.random.Generator
    _arm_rngs: list[np.random.Generator] | None
    _visible: np.ndarray
    _codes: np.ndarray
    _active: list[int]
    _nominal_camera: CameraPose
    _goal_q: np.ndarray | None
    _goal_poses: tuple[np.ndarray, np.ndarray]

    @property
    def _failure(self) -> np.ndarray:
        """Each arm's latest failure (object array: None or the reason of ``FAILURES``)."""
        return FAILURES[self._codes]

    @_failure.setter
    def _failure(self, failure: np.ndarray) -> None:
        names = list(FAILURES)
        self._codes = np.array([names.index(reason) for reason in failure], dtype=np.int8)

    def _measure(
        self, q: np.ndarray, arms: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixel features (M, 2k) px, visibility (M, k) and a failure code per arm (int8,
        an index of ``FAILURES``) of ``arms`` at ``q`` (M, joints; rad), as
        ``PKMEnv._features`` gives them for model features."""
        if self._kernels is None:
            return self._measure_numpy(q, arms)
        pixels, depths = self._kernels.project(q)
        visible, codes = self._kernels.measure(pixels, depths, self._noise(depths, arms))
        return pixels.reshape(len(q), -1), visible, codes

    def _noise(self, depths: np.ndarray, arms: np.ndarray) -> np.ndarray | None:
        """The compiled path's pixel noise (M, k, 2) px for ``arms`` with point depths
        ``depths`` (M, k) m (None without noise), drawn as ``_measure_numpy`` draws it
        (``Sensor.add_noise``): one draw for the batch from the batch generator, or a
        row from each arm's own generator for the arms with no point behind the camera."""
        sigma = self.sensor.pixel_noise
        if sigma <= 0:
            return None
        shape = (*depths.shape, 2)
        if self._arm_rngs is None:
            return self._rng.normal(0.0, sigma, shape)
        noise = np.zeros(shape)
        for row in np.flatnonzero(~np.any(depths <= 0, axis=1)):
            noise[row] = self._arm_rngs[arms[row]].normal(0.0, sigma, shape[1:])
        return noise

    def _measure_numpy(
        self, q: np.ndarray, arms: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``_measure`` in numpy: the reference of the compiled path."""
        pixels, depths = self.sensor.project_q(q)
        behind = np.any(depths <= 0, axis=1)
        pixels = np.where(behind[:, None, None], np.nan_to_num(pixels), pixels)
        if self._arm_rngs is not None and self.sensor.pixel_noise > 0:
            for row in np.flatnonzero(~behind):  # each arm's noise from its own generator
                pixels[row] = self.sensor.add_noise(pixels[row], self._arm_rngs[arms[row]])
        else:
            noisy = self.sensor.add_noise(pixels, self._rng)
            pixels = np.where(behind[:, None, None], pixels, noisy)
        inside = np.all((pixels >= 0.0) & (pixels <= self.sensor.image_corner), axis=2)
        visible = np.where(behind[:, None], depths > 0, inside)
        codes = np.where(behind, 1, np.where(visible.all(axis=1), 0, 2)).astype(np.int8)
        return pixels.reshape(len(q), -1), visible, codes

    def _remeasure(self, arms: np.ndarray) -> None:
        """Measure ``arms`` (their new episodes' first images); the other arms keep their
        latest measurement."""
        features, visible, codes = self._measure(self.q[arms], arms)
        self.features_px[arms], self._visible[arms], self._codes[arms] = features, visible, codes

    def _chain_frames(self, q: np.ndarray) -> np.ndarray:
        """``Sensor.chain_frames`` of ``q`` (M, joints; rad), compiled where the step is."""
        if self._kernels is None:
            return self.sensor.chain_frames(q)
        return self._kernels.frames(q)

    def _goal_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """``chain_pose`` of every arm at its goal, kept until a goal changes."""
        if self._goal_q is None or not np.array_equal(self._goal_q, self.q_goal):
            self._goal_q = self.q_goal.copy()
            self._goal_poses = chain_pose(self.sensor, self._chain_frames(self._goal_q))
        return self._goal_poses

    def _privileged_reset(self, info: dict[str, Any], arms: np.ndarray) -> None:
        """The single env's reset-only privileged entries for the new episodes of
        ``arms`` (a mask), each with its mask, as Sync batches them (zeros and None for
        the other arms): the goal's exact Jacobian (N, 2k, n) px/rad and the nominal
        camera (the model's: the vector env takes no camera options)."""
        if not self.options.privileged_info:
            return
        jacobians = np.zeros((self.num_envs, 2 * self.n_points, self.n_joints))
        if arms.any():
            goals = self.sensor.jacobian_frames(self._chain_frames(self.q_goal[arms]))
            jacobians[arms] = goals[..., self._active]
        cameras = np.full(self.num_envs, None, dtype=object)
        cameras[arms] = self._nominal_camera
        for key, value in (("goal_jacobian", jacobians), ("nominal_camera", cameras)):
            info[f"privileged_{key}"], info[f"_privileged_{key}"] = value, arms.copy()
