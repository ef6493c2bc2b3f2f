"""Classic calibrated image-based visual servoing: the Jacobian computed from a camera
model (the nominal calibration) and the arm's DH model, as a real visual servo does. It
is not an oracle: where the env's true camera differs from the nominal one
(``camera_error_m``, ``camera_error_deg``, ``focal_error_pct``), its Jacobian is as
wrong as that calibration."""

from __future__ import annotations

import copy

import gymnasium as gym
import mujoco
import numpy as np

from pkm_gym.envs.camera.camera_pose import CameraPose
from pkm_gym.measurement import Measurement
from pkm_gym.sensor import Sensor

from .ibvs import IBVSExactController


class CalibratedModel:
    """The perceptual map a calibrated system believes in: the env's arm (DH chain),
    its tracked points, and a camera with the nominal calibration. It holds its own copy
    of the MuJoCo model, so the true camera is never read."""

    def __init__(self, env: gym.Env) -> None:
        base = env.unwrapped
        self.model = copy.deepcopy(base.model)
        self.robot, self.view, self.points = base.robot, base.view, base.sensor.points
        self.image_size = tuple(base.image_size)
        self.active, self.held_q = np.asarray(base.active), np.asarray(base.held_q, float)
        self.cam_id = base.sensor.cam_id
        self.data = mujoco.MjData(self.model)
        self.sensor: Sensor | None = None

    def calibrate(self, camera: CameraPose) -> None:
        """Adopt the nominal calibration ``camera`` (pose in its parent body, fovy)."""
        camera.apply(self.model, self.cam_id)
        self.sensor = Sensor(self.robot, self.model, self.view, self.points, self.image_size)
        self.data.qpos[:] = self.held_q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        self.sensor.fix_camera(self.data)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Model Jacobian (2k, n) px/rad of the features with respect to the controlled
        joints at their angles ``q`` (rad; the others at their held values)."""
        if self.sensor is None:
            raise RuntimeError("calibrate() before asking for a Jacobian")
        full = self.held_q.copy()
        full[self.active] = q
        return self.sensor.jacobian(full, self.data)[:, self.active]


class IBVSCalibratedController(IBVSExactController):
    """dq = gain J^+ (s_f - s), J the calibrated model's at the measured joint angles
    (encoders); the nominal camera comes once per episode from the reset measurement's
    ``privileged_nominal_camera`` (the calibration a user would have measured). It is
    built from an env, whose MuJoCo model holds the arm and camera it models."""

    name = "ibvs-calibrated"

    def __init__(self, env: gym.Env, gain: float = 1.0, damping: float = 10.0) -> None:
        if not isinstance(env, gym.Env):
            raise ValueError(f"{self.name} models the env's arm and camera: build it from an env")
        super().__init__(env, gain, damping)
        self.calibrated = CalibratedModel(env)

    def _reset(self, m: Measurement) -> None:
        self._hidden.start()
        if "privileged_nominal_camera" not in m.privileged:
            raise ValueError(f"{self.name} needs the env's privileged_info=True")
        self.calibrated.calibrate(m.privileged["privileged_nominal_camera"])
        self.jacobian_estimate = self.calibrated.jacobian(m.q)

    def _act(self, m: Measurement) -> np.ndarray:
        self.jacobian_estimate = self.calibrated.jacobian(m.q)
        return self._servo_step(m)
