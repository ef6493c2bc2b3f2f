"""The final pose error of every bench record: the hand's (eye-in-hand: the wrist
camera's) position (mm) and orientation (deg) from its goal pose, zero when the start
is the goal, for every env id."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from pkm_gym.benchmarks.harness.episode import make_controller, run_episode
from pkm_gym.benchmarks.harness.suites import Suite
from pkm_gym.envs.pose_error import HAND_SITE, pose_error
from pkm_gym.registry import EYE_TO_HAND

ENV_IDS = [env_id for env_id in gym.registry if env_id.startswith("pkm_gym/")]


def _kwargs(env_id: str) -> dict:
    """3 joints, where the id does not fix its own (the one-marker 2-DOF ids)."""
    return {} if "n_joints" in gym.registry[env_id].kwargs else {"n_joints": 3}


def _at(model: mujoco.MjModel, q: np.ndarray) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    return data


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_record_carries_its_final_pose_error(env_id: str) -> None:
    suite = Suite(env_id, _kwargs(env_id), (0, 1))
    env = suite.make_env()
    controller = make_controller("ibvs-exact", env)
    for seed in suite.seeds:
        record = run_episode(env, controller, seed, log_steps=False)
        base = env.unwrapped
        camera = None if base.view == EYE_TO_HAND else base.sensor.cam_id
        expected = pose_error(base.data, _at(base.model, base.q_goal), camera)
        assert record["final_position_error_mm"] == pytest.approx(1000 * expected[0])
        assert record["final_orientation_error_deg"] == pytest.approx(np.degrees(expected[1]))
        assert record["final_position_error_mm"] >= 0 and record["final_orientation_error_deg"] >= 0
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_the_pose_error_is_zero_when_the_start_is_the_goal(env_id: str) -> None:
    env = gym.make(env_id, privileged_info=True, **_kwargs(env_id))
    env.reset(seed=3)
    goal = env.unwrapped.q_goal.copy()
    _, info = env.reset(options={"q_init": goal, "q_goal": goal})
    assert np.all(np.abs(info["privileged_pose_error"]) < 1e-9)
    env.close()


@pytest.mark.parametrize("env_id", ["pkm_gym/Puma560EyeInHand-v0", "pkm_gym/Puma560EyeToHand-v0"])
def test_eye_in_hand_measures_the_wrist_camera_and_eye_to_hand_the_hand(env_id: str) -> None:
    env = gym.make(env_id, privileged_info=True, n_joints=3)
    _, info = env.reset(seed=0)
    base = env.unwrapped
    now, goal = _at(base.model, base.data.qpos), _at(base.model, base.q_goal)
    eye_in_hand = base.view != EYE_TO_HAND
    here, there = (
        (now.cam(base.sensor.cam_id), goal.cam(base.sensor.cam_id))
        if eye_in_hand
        else (now.site(HAND_SITE), goal.site(HAND_SITE))
    )
    position = np.linalg.norm(here.xpos - there.xpos)
    relative = here.xmat.reshape(3, 3).T @ there.xmat.reshape(3, 3)
    angle = np.arccos(np.clip((np.trace(relative) - 1) / 2, -1, 1))
    assert info["privileged_pose_error"] == pytest.approx([position, angle], abs=1e-9)
    hand = np.linalg.norm(now.site(HAND_SITE).xpos - goal.site(HAND_SITE).xpos)
    assert (abs(position - hand) > 1e-3) == eye_in_hand  # the camera sits off the hand
    env.close()
