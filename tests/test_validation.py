"""Property-based checks of input validation (``pkm_gym.benchmarks.checks.fuzz.runner``): every
option, reset option and action of the single and the vector env, and every file the
CLI reads, is either refused with a one-line error that names it, or accepted sanely
(finite observations inside the observation space, never NaN, never a raw numpy error;
a command's expected outcome); a refused reset leaves ``step()`` refused."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pkm_gym.benchmarks.checks.fuzz import files as fuzz_files
from pkm_gym.benchmarks.checks.fuzz import vector as fuzz_vector
from pkm_gym.benchmarks.checks.fuzz.classes import (
    ACCEPTED,
    REFUSED,
    UNCLEAR,
    CaseTimeout,
    bounded,
    judge_error,
)
from pkm_gym.benchmarks.checks.fuzz.runner import (
    ACTIONS,
    ENV_ID,
    classify_action,
    classify_env_kwargs,
    classify_reset,
    env_kwargs,
    reset_options,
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
@given(options=reset_options())
def test_reset_options_refused_by_name_then_step_refused(env3: gym.Env, options) -> None:
    assert classify_reset(env3, options) != UNCLEAR, options


@settings(max_examples=30, deadline=None, suppress_health_check=FIXTURE_OK)
@given(kwargs=fuzz_vector.vector_kwargs(), seed=st.integers(0, 2**31 - 1))
def test_vector_kwargs_refused_by_name_or_accepted_sanely(kwargs: dict, seed: int) -> None:
    assert fuzz_vector.classify_vector_kwargs(kwargs, seed) != UNCLEAR, kwargs


@pytest.fixture(scope="module")
def vec3() -> gym.vector.VectorEnv:
    vec = fuzz_vector.make_vector(num_envs=fuzz_vector.ARMS, n_joints=fuzz_vector.JOINTS)
    vec.reset(seed=0)
    return vec


@settings(max_examples=60, deadline=None, suppress_health_check=FIXTURE_OK)
@given(drawn=fuzz_vector.vector_resets())
def test_vector_resets_refused_by_name_or_accepted_sanely(vec3, drawn) -> None:
    assert fuzz_vector.classify_vector_reset(vec3, *drawn) != UNCLEAR, drawn


@settings(max_examples=40, deadline=None, suppress_health_check=FIXTURE_OK)
@given(actions=fuzz_vector.VECTOR_ACTIONS)
def test_vector_actions_refused_by_name_or_accepted_sanely(vec3, actions) -> None:
    assert fuzz_vector.classify_vector_action(vec3, actions) != UNCLEAR, actions


FILE_CASES = {  # few: a case runs a command on its files (a report plots)
    "suite TOML": 8,
    "preferences": 10,
    "report episodes.jsonl": 2,
    "resume episodes.jsonl": 5,
    "replay episodes.jsonl": 3,
    "servo image folders": 4,
}


@pytest.mark.parametrize("kind", FILE_CASES)
def test_cli_files_refused_clearly_or_accepted_sanely(kind: str) -> None:
    strategy, classify = fuzz_files.FILE_KINDS[kind]

    @settings(
        max_examples=FILE_CASES[kind],
        deadline=None,
        database=None,
        suppress_health_check=FIXTURE_OK,
    )
    @given(drawn=strategy)
    def check(drawn):
        assert classify(drawn) != UNCLEAR, drawn

    check()


def test_the_classes_tell_a_clear_refusal_from_an_unclear_one() -> None:
    # The classifier itself: a one-line named refusal, an unnamed or repr-like error
    # and a hang are told apart.
    assert judge_error("k", 0, ValueError("episodes.jsonl, line 2: bad"), ["episodes"]) == REFUSED
    assert judge_error("k", 0, ValueError("bad\nworse"), ["bad"]) == UNCLEAR
    assert judge_error("k", 0, KeyError("suite"), ["suite"]) == UNCLEAR
    assert classify_reset(gym.make(ENV_ID, n_joints=3), None) == ACCEPTED
    with pytest.raises(CaseTimeout), bounded(0.05):
        while True:
            pass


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
