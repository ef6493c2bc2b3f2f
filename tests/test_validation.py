"""Property-based checks of the env's input validation (``pkm_gym.benchmarks.fuzz``):
every option, reset option and action is either refused with a one-line error that
names it, or accepted with finite observations inside the observation space (never NaN,
never a raw numpy error); a refused reset leaves ``step()`` refused."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pkm_gym.benchmarks.fuzz import (
    ACTIONS,
    ENV_ID,
    JOINTS,
    UNCLEAR,
    classify_action,
    classify_env_kwargs,
    classify_reset_option,
    env_kwargs,
)

from pkm_gym.envs.options import EnvOptions

FIXTURE_OK = [HealthCheck.function_scoped_fixture, HealthCheck.too_slow]


@settings(max_examples=80, deadline=None, suppress_health_check=FIXTURE_OK)
@given(kwargs=env_kwargs(), seed=st.integers(0, 2**31 - 1))
def test_env_options_refused_by_name_or_accepted_sanely(kwargs: dict, seed: int) -> None:
    assert classify_env_kwargs(kwargs, seed) != UNCLEAR, kwargs


@pytest.fixture(scope="module")
def env3() -> gym.Env:
    return gym.make(ENV_ID, n_joints=3, start_within_rad=0.5)


@settings(max_examples=120, deadline=None, suppress_health_check=FIXTURE_OK)
@given(action=ACTIONS)
def test_actions_refused_by_name_or_accepted_sanely(env3: gym.Env, action: np.ndarray) -> None:
    assert classify_action(env3, action) != UNCLEAR, action


@settings(max_examples=80, deadline=None, suppress_health_check=FIXTURE_OK)
@given(name=st.sampled_from(["q_init", "q_goal"]), q=JOINTS)
def test_reset_options_refused_by_name_then_step_refused(env3: gym.Env, name: str, q) -> None:
    assert classify_reset_option(env3, name, q) != UNCLEAR, (name, q)


def test_renamed_options_warn_and_keep_their_meaning() -> None:
    with pytest.warns(DeprecationWarning, match="start_within_rad"):
        old = EnvOptions.from_kwargs(goal_radius=0.4)
    assert old.start_within_rad == 0.4
    with pytest.warns(DeprecationWarning, match="camera_jitter_m"):
        jitter = EnvOptions.from_kwargs(camera_jitter=0.02)
    assert (jitter.camera_jitter_m, jitter.camera_jitter_rad) == (0.02, 0.01)


def test_position_control_observations_stay_in_space() -> None:
    env = gym.make(ENV_ID, n_joints=6, control="position", start_within_rad=1.0)
    env.action_space.seed(0)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        for _ in range(40):
            obs, _, terminated, truncated, _ = env.step(np.sign(env.action_space.sample()))
            assert env.observation_space.contains(obs)
            if terminated or truncated:
                break


def test_a_copy_of_an_env_never_reset_refuses_step_before_reset() -> None:
    import copy

    env = gym.make(ENV_ID, n_joints=3).unwrapped
    with pytest.raises(RuntimeError, match="reset"):
        copy.deepcopy(env).step(np.zeros(3))


def test_seeded_image_resets_never_raise_where_a_marker_hid_behind_the_hand() -> None:
    # Js10EyeToHand seed 137 once drew a goal whose red marker sat behind the wrist, the
    # centre ray clear through a gap: image resets refused it with features_lost.
    env = gym.make("pkm_gym/Js10EyeToHand-v0", features="image")
    for seed in range(130, 140):
        _, info = env.reset(seed=seed)
        assert info["failure"] is None
        assert np.all(np.isfinite(info["goal_px"]))
    env.close()


def test_image_tasks_keep_marker_discs_apart_and_unhidden() -> None:
    env = gym.make("pkm_gym/Puma560EyeToHand-v0", features="image").unwrapped
    assert env.task.disjoint_discs
    assert not gym.make("pkm_gym/Puma560EyeToHand-v0").unwrapped.task.disjoint_discs
    for seed in range(5):
        env.reset(seed=seed)
        assert env.sensor.discs_apart(env._goal_data) and env.sensor.discs_apart(env.data)
    env.close()


def test_position_control_reset_clears_the_simulation_state() -> None:
    env = gym.make(ENV_ID, n_joints=3, control="position", start_within_rad=0.5).unwrapped
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.ones(3, dtype=np.float32))
    assert env.data.time > 0 and np.any(env.data.qacc_warmstart != 0)
    env.reset(seed=1)
    assert env.data.time == 0.0
    assert not np.any(env.data.qacc_warmstart)
