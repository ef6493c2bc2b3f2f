"""The task camera at each reset: its nominal calibration (the model's, or a random draw
with ``random_camera``), then the true camera the env renders and projects with: the
nominal one jittered (``camera_jitter_m``/``_rad``, fixed camera) and miscalibrated
(``camera_error_m``/``_deg``, ``focal_error_pct``)."""

from __future__ import annotations

import mujoco
import numpy as np

from pkm_gym.envs.camera.camera_jitter import jitter_camera
from pkm_gym.envs.camera.camera_pose import CameraPose, with_error
from pkm_gym.envs.camera.random_camera import random_camera, working_ball
from pkm_gym.envs.options import EnvOptions
from pkm_gym.robots import get_style

# Mixed into the reset seed: the camera's own random stream, apart from the task's.
CAMERA_STREAM = 0xCA3E4A


class TaskCamera:
    """Sets the task camera of ``model`` at each ``reset`` and keeps its nominal pose.

    Random poses and calibration errors come from a stream of their own, seeded by the
    reset seed, so that a seed draws the same task configurations' random numbers with
    or without them and the same error directions at every error level. The jitter
    draws from the env's generator, as it always has."""

    def __init__(self, model: mujoco.MjModel, cam_id: int, fixed: bool, options: EnvOptions):
        self.model, self.cam_id, self.fixed, self.options = model, cam_id, fixed, options
        self.initial = CameraPose.from_model(model, cam_id)
        self.nominal = self.initial
        self._rng: np.random.Generator | None = None
        style = get_style(options.robot)
        self._ball = working_ball(
            np.array(style.fixed_camera_eye),
            np.array(style.fixed_camera_target),
            self.initial.fovy_deg,
        )

    @property
    def miscalibrated(self) -> bool:
        """True when the true camera differs from the nominal one by a set error."""
        o = self.options
        return o.camera_error_m > 0 or o.camera_error_deg > 0 or o.focal_error_pct > 0

    @property
    def changes_model(self) -> bool:
        """True when a reset can change what the sensor reads of the camera at build
        time (focal length; wrist camera pose in the hand); the jitter alone does not."""
        return self.options.random_camera or self.miscalibrated

    def reset(self, np_random: np.random.Generator, seed: int | None) -> CameraPose:
        """Set the camera for a new episode; returns its nominal calibration."""
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(None if seed is None else (CAMERA_STREAM, seed))
        o = self.options
        self.nominal = self.initial
        if o.random_camera:
            self.nominal = random_camera(*self._ball, self._rng)
        self.nominal.apply(self.model, self.cam_id)
        if self.fixed:
            jitter_camera(
                self.model,
                self.cam_id,
                (self.nominal.pos, self.nominal.quat),
                np_random,
                o.camera_jitter_m,
                o.camera_jitter_rad,
            )
        if self.miscalibrated:
            current = CameraPose.from_model(self.model, self.cam_id)
            true = with_error(
                current, self._rng, o.camera_error_m, o.camera_error_deg, o.focal_error_pct
            )
            true.apply(self.model, self.cam_id)
        return self.nominal
