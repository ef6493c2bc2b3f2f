"""Randomising the fixed camera: its pose drawn around the nominal one at each reset."""

from __future__ import annotations

import mujoco
import numpy as np

from pkm_gym.envs.camera.camera_pose import turned


def jitter_camera(
    model: mujoco.MjModel,
    cam_id: int,
    nominal: tuple[np.ndarray, np.ndarray],
    rng: np.random.Generator,
    sigma_m: float,
    sigma_rad: float,
) -> None:
    """Set camera ``cam_id`` to its ``nominal`` (position m, quaternion) moved by a
    Gaussian offset of ``sigma_m`` m per axis and turned by a Gaussian axis-angle of
    ``sigma_rad`` rad per component (world frame); exactly nominal when both are 0."""
    pos, quat = nominal
    model.cam_pos[cam_id] = pos
    model.cam_quat[cam_id] = quat
    if sigma_m <= 0 and sigma_rad <= 0:
        return
    model.cam_pos[cam_id] = pos + rng.normal(0, sigma_m, 3)
    axis_angle = rng.normal(0, sigma_rad, 3)
    angle = float(np.linalg.norm(axis_angle))
    model.cam_quat[cam_id] = turned(quat, axis_angle / max(angle, 1e-12), angle)
