"""Seeded sampling of arm configurations that keep chosen points in a camera's view."""

from __future__ import annotations

import mujoco
import numpy as np

from pkm_gym.camera import PinholeCamera
from pkm_gym.features import site_positions
from pkm_gym.kinematics import Robot


def unoccluded(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    origin: np.ndarray,
    targets: np.ndarray,
    clearance: float,
    hidden_groups: tuple[int, ...] = (),
) -> np.ndarray:
    """Mask (k,): no geom of a shown group lies on the segment from ``origin`` to each
    target (world, m) before ``clearance`` m short of it (a marker's radius)."""
    groups = np.ones(6, dtype=np.uint8)
    groups[list(hidden_groups)] = 0
    geom_id = np.zeros(1, dtype=np.int32)
    clear = np.empty(len(targets), dtype=bool)
    for i, target in enumerate(targets):
        ray = target - origin
        distance = float(np.linalg.norm(ray))
        hit = mujoco.mj_ray(model, data, origin, ray / distance, groups, 1, -1, geom_id)
        clear[i] = hit < 0 or hit >= distance - clearance
    return clear


def sample_viewed_configuration(
    robot: Robot,
    model: mujoco.MjModel,
    data: mujoco.MjData,
    camera: str,
    sites: list[str],
    rng: np.random.Generator,
    image_size: tuple[int, int] = (640, 480),
    margin_px: float = 20.0,
    min_depth: float = 0.15,
    hidden_groups: tuple[int, ...] = (),
    clearance: float = 0.02,
    min_camera_height: float = 0.2,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
    line_of_sight: bool = True,
    max_tries: int = 100_000,
) -> np.ndarray:
    """A joint configuration (rad), uniform within ``bounds`` (default: the joint limits;
    equal bounds hold a joint), at which every named site projects at least
    ``margin_px`` inside the ``camera`` image and at least ``min_depth`` m in front of
    it, the camera at least ``min_camera_height`` m above the floor (no grazing views
    of the floor board), with a clear line of sight (no geom outside ``hidden_groups``
    nearer than ``clearance`` m short of the site; skipped when not ``line_of_sight``,
    for points inside the arm such as the frame 6 origin). Leaves ``data`` at that
    configuration (kinematics and cameras updated). RuntimeError after ``max_tries``
    rejected draws."""
    low, high = bounds if bounds is not None else (robot.q_min, robot.q_max)
    width, height = image_size
    cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    for _ in range(max_tries):
        q = rng.uniform(low, high)
        data.qpos[: robot.n_joints] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
        origin = data.cam_xpos[cam_id]
        if origin[2] < min_camera_height:
            continue
        cam = PinholeCamera.from_mujoco(model, data, camera, width, height)
        points = site_positions(model, data, sites)
        pixels, depths = cam.project(points)
        if not np.all(cam.in_image(pixels, depths, margin_px) & (depths >= min_depth)):
            continue
        if not line_of_sight or np.all(
            unoccluded(model, data, origin, points, clearance, hidden_groups)
        ):
            return q
    raise RuntimeError(
        f"no configuration of {robot.name} in {max_tries} draws keeps {sites} in view of {camera}"
    )
