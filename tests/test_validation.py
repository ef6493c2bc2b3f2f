"""Property-based checks of the env's input validation: every option, reset option and
action is either refused with an error that names it, or accepted with finite
observations inside the observation space (never NaN, never a raw numpy error)."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym.envs.options import EnvOptions

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
JUNK = st.one_of(
    st.none(),
    st.booleans(),
    st.sampled_from(["", "0.05", "3", "False", "eye_in_hand", "nan"]),
    st.sampled_from([float("nan"), float("inf"), -float("inf"), -1.0, 0.0, 1e9, 3.0, 2, 6]),
    st.lists(st.integers(-5, 700), max_size=3),
)
VALID = {
    "camera": st.sampled_from(["eye_to_hand", "eye_in_hand"]),
    "n_joints": st.sampled_from([2, 3, 6]),
    "n_markers": st.sampled_from([None, 1, 3, 4]),
    "landmarks": st.sampled_from(["board", "far"]),
    "image_size": st.tuples(st.integers(16, 800), st.integers(16, 600)),
    "max_step": st.floats(0.001, 0.3),
    "success_px": st.floats(0.1, 10.0),
    "pixel_noise": st.floats(0.0, 2.0),
    "camera_jitter_m": st.floats(0.0, 0.02),
    "reward": st.sampled_from(["dense", "sparse"]),
    "terminate_on_success": st.booleans(),
    "margin_px": st.floats(0.0, 80.0),
    "start_within_rad": st.one_of(st.none(), st.floats(0.05, 2.0)),
}


@st.composite
def env_kwargs(draw) -> dict:
    names = draw(st.lists(st.sampled_from(sorted(VALID)), max_size=4, unique=True))
    kwargs = {}
    for name in names:
        kwargs[name] = draw(st.one_of(VALID[name], JUNK) if draw(st.booleans()) else VALID[name])
    if draw(st.integers(0, 9)) == 0:
        kwargs[draw(st.sampled_from(["n_joint", "goal", "cam"]))] = 1
    return kwargs


def _accepted_episode(env: gym.Env, seed: int) -> None:
    obs, _ = env.reset(seed=seed)
    for _ in range(3):
        assert env.observation_space.contains(obs)
        assert all(np.all(np.isfinite(v)) for v in obs.values())
        obs, reward, terminated, _, _ = env.step(env.action_space.sample())
        assert np.isfinite(reward)
        if terminated:
            break


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kwargs=env_kwargs(), seed=st.integers(0, 2**31 - 1))
def test_env_options_refused_by_name_or_accepted_sanely(kwargs: dict, seed: int) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            env = gym.make(ENV_ID, **kwargs)
        except (ValueError, TypeError) as error:
            message = str(error)
            assert any(name in message for name in kwargs), message
            assert "\n" not in message
            return
    env.action_space.seed(seed)
    _accepted_episode(env, seed)


ACTIONS = st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=4).map(np.array),
    st.lists(st.sampled_from(["0.1", "a"]), min_size=3, max_size=3).map(np.array),
    st.lists(st.booleans(), min_size=3, max_size=3).map(np.array),
    st.lists(st.complex_numbers(max_magnitude=2), min_size=3, max_size=3).map(np.array),
    st.just(np.zeros(3, dtype="datetime64[s]")),
)


@pytest.fixture(scope="module")
def env3() -> gym.Env:
    return gym.make(ENV_ID, n_joints=3, start_within_rad=0.5)


@settings(
    max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(action=ACTIONS)
def test_actions_refused_by_name_or_accepted_sanely(env3: gym.Env, action: np.ndarray) -> None:
    obs, _ = env3.reset(seed=0)
    try:
        obs, reward, *_ = env3.step(action)
    except ValueError as error:
        assert "action" in str(error)
        return
    assert env3.observation_space.contains(obs) and np.isfinite(reward)


Q = st.one_of(
    st.lists(st.floats(-4, 4), min_size=3, max_size=3),
    st.lists(st.floats(-4, 4), min_size=6, max_size=6),
    st.lists(st.floats(allow_nan=True), min_size=3, max_size=3),
    st.lists(st.sampled_from(["1", "x"]), min_size=3, max_size=3),
    st.integers(),
)


@settings(
    max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(name=st.sampled_from(["q_init", "q_goal"]), q=Q)
def test_reset_options_refused_by_name_then_step_refused(env3: gym.Env, name: str, q) -> None:
    env3.reset(seed=0)
    try:
        obs, _ = env3.reset(options={name: q})
    except ValueError as error:
        assert name in str(error)
        with pytest.raises(RuntimeError, match="reset"):  # never steps from a refused task
            env3.unwrapped.step(np.zeros(3))
        return
    assert env3.observation_space.contains(obs)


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


def test_a_copied_env_refuses_step_before_reset() -> None:
    import copy

    env = gym.make(ENV_ID, n_joints=3).unwrapped
    env.reset(seed=0)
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
