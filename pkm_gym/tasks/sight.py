"""The arm posed and its tracked points' lines of sight: ``pose`` puts an ``MjData`` at
joint angles; ``unoccluded`` casts MuJoCo's rays to the points of one configuration,
``unoccluded_batch`` tests a batch of configurations at once (``SightLines``), casting
rays only where that test is unsure."""

from __future__ import annotations

import mujoco
import numpy as np

from pkm_gym.sensor import Sensor
from pkm_gym.tasks.line_of_sight import SightLines

LOS_CLEARANCE = 0.02  # m: a ray may meet a geom this far short of a point (its marker)


def pose(model: mujoco.MjModel, data: mujoco.MjData, q: np.ndarray) -> None:
    """Put ``data`` at joint angles ``q`` (rad): body, site and camera poses updated."""
    data.qpos[: len(q)] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)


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


RIM_FRACTION = 0.7  # rim rays aim this far out from a point's centre, in its radius


def rim_points(origin: np.ndarray, points: np.ndarray, sensor: Sensor) -> list[np.ndarray]:
    """Four points per tracked point (k, 3 each; world, m) at ``RIM_FRACTION`` of its
    site's radius from its centre, across the line of sight from ``origin``."""
    radii = RIM_FRACTION * sensor.model.site_size[sensor.site_ids, :1]
    sight = points - origin
    sight /= np.linalg.norm(sight, axis=1, keepdims=True)
    helper = np.where(np.abs(sight[:, 2:]) < 0.9, [0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
    across = np.cross(sight, helper)
    across /= np.linalg.norm(across, axis=1, keepdims=True)
    other = np.cross(sight, across)
    return [points + sign * radii * axis for axis in (across, other) for sign in (1.0, -1.0)]


def sight_rays(
    sensor: Sensor, data: mujoco.MjData, frames: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Camera centres (M, 3) and tracked points (M, k, 3), world, m, of the arm at DH
    ``frames`` (M, n + 1, 4, 4; world): the wrist camera and the markers ride on frame
    n, the fixed camera's centre is ``data``'s and the landmarks stay in the world."""
    hands = frames[:, -1]
    if sensor.points.in_hand:
        targets = (hands[:, :3, :3] @ sensor.points_local.T).transpose(0, 2, 1)
        targets += hands[:, None, :3, 3]
    else:
        targets = np.broadcast_to(sensor.points_world, (len(frames), *sensor.points_world.shape))
    if sensor.moves_with_hand:
        origins = (hands @ sensor.camera_in_hand)[:, :3, 3]
    else:
        origins = np.broadcast_to(data.cam_xpos[sensor.cam_id], (len(frames), 3)).copy()
    return origins, targets


def unoccluded_batch(
    sight: SightLines, sensor: Sensor, data: mujoco.MjData, q: np.ndarray, clearance: float
) -> np.ndarray:
    """Mask (M,): every tracked point of configuration ``q[i]`` (rad) in sight, as
    ``unoccluded`` decides it with MuJoCo's rays: the batched test decides, and the
    rays it leaves unsure (grazing) are cast with mj_ray (``data`` is posed for them)."""
    frames = sight.frames(q)
    origins, targets = sight_rays(sensor, data, frames)
    verdict = sight.check(frames, origins, targets, clearance)
    clear = ~verdict.blocked.any(axis=1)
    for row in np.flatnonzero(clear & verdict.unsure.any(axis=1)):
        pose(sensor.model, data, q[row])
        points = data.site_xpos[sensor.site_ids][verdict.unsure[row]]
        origin = data.cam_xpos[sensor.cam_id]
        hidden = sensor.points.hidden_groups
        clear[row] = np.all(unoccluded(sensor.model, data, origin, points, clearance, hidden))
    return clear
