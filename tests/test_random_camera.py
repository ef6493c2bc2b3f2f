"""Random fixed cameras: drawn from the documented distribution, seeded, looking at the
working ball and keeping it inside the field of view; the env draws one per reset."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym.envs.camera.camera_pose import CameraPose
from pkm_gym.envs.camera.random_camera import (
    CameraDistribution,
    look_at_quat,
    random_camera,
    working_ball,
)

PUMA = "pkm_gym/Puma560EyeToHand-v0"


def _axes(pose: CameraPose) -> np.ndarray:
    """Columns: the camera's x (right), y (up), z (back) in world axes."""
    matrix = np.zeros(9)
    mujoco.mju_quat2Mat(matrix, pose.quat)
    return matrix.reshape(3, 3)


def test_look_at_points_the_optical_axis_at_the_target_and_rolls() -> None:
    eye, target = np.array([2.0, -1.0, 1.5]), np.array([0.1, 0.2, 0.6])
    level = _axes(CameraPose(eye, look_at_quat(eye, target, 0.0), 45.0))
    forward = (target - eye) / np.linalg.norm(target - eye)
    np.testing.assert_allclose(-level[:, 2], forward, atol=1e-12)
    assert abs(level[2, 0]) < 1e-12  # no roll: the image x axis is horizontal
    rolled = _axes(CameraPose(eye, look_at_quat(eye, target, np.radians(20.0)), 45.0))
    np.testing.assert_allclose(-rolled[:, 2], forward, atol=1e-12)
    angle = np.degrees(np.arccos(np.clip(level[:, 0] @ rolled[:, 0], -1, 1)))
    assert angle == pytest.approx(20.0)


def test_draws_stay_in_the_distribution_and_frame_the_working_ball() -> None:
    centre, radius = working_ball(np.array([1.9, -1.75, 1.75]), np.array([0.15, 0.1, 0.7]), 45.0)
    assert radius == pytest.approx(2.75 * np.sin(np.radians(22.5)), rel=1e-2)
    d = CameraDistribution()
    rng = np.random.default_rng(0)
    azimuths = []
    for _ in range(200):
        pose = random_camera(centre, radius, rng, d)
        assert d.fovy_deg[0] <= pose.fovy_deg <= d.fovy_deg[1]
        offset = pose.pos - centre
        distance = np.linalg.norm(offset)
        elevation = np.degrees(np.arcsin(offset[2] / distance))
        assert d.elevation_deg[0] - 5 <= elevation <= d.elevation_deg[1] + 5  # look-at jitter
        axes = _axes(pose)
        to_centre = -offset / distance
        off_axis = np.degrees(np.arccos(np.clip(-axes[:, 2] @ to_centre, -1, 1)))
        ball = np.degrees(np.arcsin(radius / distance))
        assert off_axis + ball <= pose.fovy_deg / 2 + 5.0  # fits but for the look-at jitter
        azimuths.append(np.degrees(np.arctan2(offset[1], offset[0])))
    assert np.ptp(azimuths) > 300  # all the way round the arm


def test_env_draws_a_camera_per_reset_seeded() -> None:
    env = gym.make(PUMA, n_joints=3, start_within_rad=0.5, random_camera=True)
    base = env.unwrapped
    cam = base.sensor.cam_id
    env.reset(seed=5)
    first = base.model.cam_pos[cam].copy(), float(base.model.cam_fovy[cam])
    env.reset(seed=6)
    assert not np.allclose(base.model.cam_pos[cam], first[0])
    env.reset(seed=5)
    np.testing.assert_array_equal(base.model.cam_pos[cam], first[0])
    assert base.sensor.focal == pytest.approx(240.0 / np.tan(np.radians(first[1]) / 2))
    obs, info = env.reset(seed=7)
    assert info["failure"] is None and env.observation_space.contains(obs)


def test_the_task_random_numbers_do_not_depend_on_the_camera_stream() -> None:
    nominal = gym.make(PUMA, n_joints=6, start_within_rad=0.5, camera_error_deg=0.0)
    off = gym.make(PUMA, n_joints=6, start_within_rad=0.5, focal_error_pct=0.001)
    nominal.reset(seed=3)
    off.reset(seed=3)
    q_a, q_b = nominal.unwrapped.data.qpos.copy(), off.unwrapped.data.qpos.copy()
    np.testing.assert_array_equal(q_a, q_b)  # same draws; the camera's come apart


def test_random_camera_needs_the_fixed_camera() -> None:
    with pytest.raises(ValueError, match="random_camera"):
        gym.make("pkm_gym/Puma560EyeInHand-v0", random_camera=True)
