"""Randomly placed fixed cameras (the report's section 3.3: camera parameters f, x_c,
y_c, z_c, phi, theta, psi chosen at random so that the arm stays in the field of view).

A pose is drawn around the arm's working volume, the ball the nominal camera frames:
centred on the nominal look-at point (the arm's style, ``fixed_camera_target``, world m)
with the largest radius the nominal vertical field of view holds whole there,
``|eye - target| sin(fovy / 2)`` (1.05 m for the PUMA 560, 1.37 m for the Js-10). The
camera looks at that centre moved by a look-at jitter, from a random azimuth and
elevation, at a distance that keeps the whole ball inside the vertical (the narrower)
field of view of its drawn focal length, turned by a random roll about its optical
axis. Tasks are then drawn as for the nominal camera: configurations whose markers are
all in view and unoccluded.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from pkm_gym.envs.camera.camera_pose import CameraPose


@dataclass(frozen=True)
class CameraDistribution:
    """Independent uniform draws (angles deg, lengths m): ``azimuth_deg`` about the
    vertical through the look-at point (0 along world x), ``elevation_deg`` above the
    horizontal, ``roll_deg`` about the optical axis, ``fovy_deg`` the vertical field of
    view, ``distance_factor`` times the distance at which the working ball just fills
    the vertical field, ``radius / sin(fovy / 2)``, and ``look_at_jitter_m`` per world
    axis of the look-at point (its 0.17 m at most turn the ball off the optical axis by
    at most 5 deg)."""

    azimuth_deg: tuple[float, float] = (-180.0, 180.0)
    elevation_deg: tuple[float, float] = (10.0, 60.0)
    roll_deg: tuple[float, float] = (-30.0, 30.0)
    fovy_deg: tuple[float, float] = (35.0, 60.0)
    distance_factor: tuple[float, float] = (1.0, 1.3)
    look_at_jitter_m: float = 0.1


def look_at_quat(eye: np.ndarray, target: np.ndarray, roll_rad: float) -> np.ndarray:
    """MuJoCo camera quaternion (w, x, y, z) at ``eye`` looking at ``target`` (world, m)
    with the world z axis up, then turned by ``roll_rad`` about its optical axis."""
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    cos, sin = np.cos(roll_rad), np.sin(roll_rad)
    right, up = cos * right + sin * up, cos * up - sin * right
    frame = np.column_stack([right, up, -forward])  # camera x, y, z in world axes
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, frame.ravel())
    return quat


def random_camera(
    target: np.ndarray,
    radius: float,
    rng: np.random.Generator,
    distribution: CameraDistribution = CameraDistribution(),
) -> CameraPose:
    """A fixed-camera pose (world frame) drawn from ``distribution`` around the working
    ball of centre ``target`` (m) and ``radius`` (m); see the module doc."""
    d = distribution
    azimuth, elevation, roll = np.radians(
        [rng.uniform(*d.azimuth_deg), rng.uniform(*d.elevation_deg), rng.uniform(*d.roll_deg)]
    )
    fovy = float(rng.uniform(*d.fovy_deg))
    distance = radius / np.sin(np.radians(fovy) / 2.0) * rng.uniform(*d.distance_factor)
    look_at = np.asarray(target, float) + rng.uniform(-1.0, 1.0, 3) * d.look_at_jitter_m
    flat = np.cos(elevation)
    direction = np.array([flat * np.cos(azimuth), flat * np.sin(azimuth), np.sin(elevation)])
    eye = look_at + distance * direction
    return CameraPose(eye, look_at_quat(eye, look_at, roll), fovy)


def working_ball(eye: np.ndarray, target: np.ndarray, fovy_deg: float) -> tuple[np.ndarray, float]:
    """Centre (m) and radius (m) of the ball a nominal camera at ``eye`` looking at
    ``target`` frames: the largest ball about the target its vertical field holds."""
    target = np.asarray(target, float)
    distance = float(np.linalg.norm(target - np.asarray(eye, float)))
    return target, distance * float(np.sin(np.radians(fovy_deg) / 2.0))
