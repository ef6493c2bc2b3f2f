"""Contracts every registered env id and every controller must keep, drawn from the
registry: a new robot, task variant or controller is covered without a new test."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym import controllers
from pkm_gym.registry import all_env_ids

ENV_IDS = all_env_ids()
LOCAL = {"start_within_rad": 0.5}


def _kwargs(env_id: str) -> dict:
    """Local tasks for the robot x view ids (3 joints keeps the checks quick)."""
    return {} if env_id.endswith(("TwoDof-v0", "FarLandmark-v0")) else {"n_joints": 3, **LOCAL}


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_passes_gymnasium_and_sb3_checks(env_id: str) -> None:
    env = gym.make(env_id, **_kwargs(env_id))
    check_env(env.unwrapped, skip_render_check=True)
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3_checker.check_env(env.unwrapped, warn=False)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_is_deterministic_in_space_and_rewards_as_computed(env_id: str) -> None:
    runs = []
    for _ in range(2):
        env = gym.make(env_id, **_kwargs(env_id))
        obs, info = env.reset(seed=11)
        env.action_space.seed(11)
        trace = [obs]
        for _ in range(15):
            previous = {key: value.copy() for key, value in obs.items()}
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert env.observation_space.contains(obs)
            for key, value in previous.items():  # the last observation was not reused
                np.testing.assert_array_equal(trace[-1][key], value)
            base = env.unwrapped
            assert info["rms_px"] > 0
            expected = base.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
            assert reward == pytest.approx(float(expected), abs=0.0)
            trace.append(obs)
            if terminated or truncated:
                break
        runs.append(trace)
    for first, second in zip(*runs, strict=True):
        for key in first:
            np.testing.assert_array_equal(first[key], second[key])


def _episode_actions(name: str, env_id: str, steps: int = 20) -> list[np.ndarray]:
    env = gym.make(env_id, privileged_info=True, **_kwargs(env_id))
    controller = controllers.make(name, env)
    obs, info = env.reset(seed=3)
    controller.reset(obs, info)
    controller.reset(obs, info)  # resetting twice is the same as once
    actions = []
    for _ in range(steps):
        action = controller.act(obs, info)
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    return actions


@pytest.mark.parametrize("name", sorted(controllers.CONTROLLERS))
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_controller_acts_within_bounds_and_reproducibly(name: str, env_id: str) -> None:
    actions = _episode_actions(name, env_id)
    assert actions
    for action in actions:
        assert action.shape == gym.make(env_id, **_kwargs(env_id)).action_space.shape
        assert np.all(np.isfinite(action)) and np.all(np.abs(action) <= 1.0)
    again = _episode_actions(name, env_id)
    for first, second in zip(actions, again, strict=True):
        np.testing.assert_array_equal(first, second)


@pytest.mark.parametrize("name", sorted(controllers.CONTROLLERS))
def test_only_oracles_read_privileged_information(name: str) -> None:
    env_id = ENV_IDS[0]
    env = gym.make(env_id, **_kwargs(env_id))  # privileged_info off
    controller = controllers.make(name, env)
    obs, info = env.reset(seed=0)
    assert not [key for key in info if key.startswith("privileged")]
    if controller.privileged:
        with pytest.raises(ValueError, match="privileged_info=True"):
            controller.reset(obs, info)
            controller.act(obs, info)
    else:
        controller.reset(obs, info)
        assert np.all(np.isfinite(controller.act(obs, info)))


def test_goal_ghost_is_drawn() -> None:
    from pkm_gym.rendering import scene_option, set_render_quality

    env = gym.make(ENV_IDS[0], render_mode="rgb_array", render_overlay=False, **LOCAL)
    env.reset(seed=0)
    base = env.unwrapped
    with_ghost = env.render()
    renderer = base.frames._get()
    set_render_quality(base.model, video=True)
    renderer.update_scene(
        base.data, camera=base.camera_name, scene_option=scene_option(base.hidden_groups)
    )
    without_ghost = renderer.render()
    changed = np.any(with_ghost != without_ghost, axis=2).mean()
    assert changed > 0.002, f"only {changed:.4%} of the pixels show the ghost"
    env.close()
