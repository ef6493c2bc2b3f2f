"""The native vector env against N single envs on the same tasks, its Gymnasium vector
semantics (autoreset, info masks, spaces) and the options it refuses."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym.registry import robot_view_ids

N = 6
IDS = list(robot_view_ids())


def _vector(env_id: str, **kwargs) -> gym.vector.VectorEnv:
    return gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point", **kwargs)


def _start_single(single: gym.Env, vec, i: int):
    base = vec.unwrapped
    return single.reset(options={"q_init": base.q_start[i], "q_goal": base.q_goal[i]})


def _same_obs(vector_obs: dict, i: int, single_obs: dict) -> None:
    for key, value in single_obs.items():
        np.testing.assert_array_max_ulp(vector_obs[key][i], value, maxulp=1)


@pytest.mark.parametrize("n_joints", [3, 6])
@pytest.mark.parametrize("env_id", IDS)
def test_vector_env_equals_single_envs_over_230_steps_with_autoresets(env_id, n_joints) -> None:
    kwargs = {"n_joints": n_joints, "start_within_rad": 0.6}
    vec = _vector(env_id, **kwargs)
    singles = [gym.make(env_id, **kwargs) for _ in range(N)]
    obs, info = vec.reset(seed=5)
    for i, single in enumerate(singles):
        single_obs, single_info = _start_single(single, vec, i)
        _same_obs(obs, i, single_obs)
        np.testing.assert_allclose(info["features_px"][i], single_info["features_px"], atol=1e-9)
    rng = np.random.default_rng(0)
    pending = np.zeros(N, dtype=bool)
    resets = 0
    for _ in range(230):  # past the 200-step limit: every arm restarts at least once
        actions = rng.uniform(-1.0, 1.0, (N, n_joints)) * 0.6
        obs, rewards, terminated, truncated, info = vec.step(actions)
        for i, single in enumerate(singles):
            if pending[i]:  # next-step autoreset: the vector env started a new task
                single_obs, single_info = _start_single(single, vec, i)
                assert rewards[i] == 0.0 and not terminated[i] and not truncated[i]
                resets += 1
            else:
                single_obs, reward, term, trunc, single_info = single.step(actions[i])
                assert rewards[i] == pytest.approx(reward, abs=1e-9)
                assert (terminated[i], truncated[i]) == (term, trunc)
                assert info["failure"][i] == single_info["failure"]
            _same_obs(obs, i, single_obs)
            np.testing.assert_allclose(
                info["features_px"][i], single_info["features_px"], atol=1e-9
            )
            assert info["rms_px"][i] == pytest.approx(single_info["rms_px"], abs=1e-9)
        pending = terminated | truncated
    assert resets >= N


def test_seeded_reset_is_reproducible_and_viewable() -> None:
    first = _vector(IDS[0], n_joints=6, start_within_rad=1.0)
    second = _vector(IDS[0], n_joints=6, start_within_rad=1.0)
    obs_a, info_a = first.reset(seed=3)
    obs_b, _ = second.reset(seed=3)
    for key in obs_a:
        np.testing.assert_array_equal(obs_a[key], obs_b[key])
    assert first.observation_space.contains(obs_a)
    assert info_a["_features_px"].all() and (info_a["failure"] == None).all()  # noqa: E711
    base = first.unwrapped
    within = np.abs(base.q_start - base.q_goal)[:, :6].max()
    assert within <= 1.0 + 1e-12
    obs_c, _ = first.reset(seed=4)
    assert not np.array_equal(obs_a["desired_goal"], obs_c["desired_goal"])


def test_same_step_autoreset_returns_final_observations() -> None:
    vec = gym.make_vec(
        IDS[1],
        num_envs=N,
        vectorization_mode="vector_entry_point",
        n_joints=3,
        autoreset_mode="SameStep",
    )
    vec.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(200):
        obs, _, terminated, truncated, info = vec.step(rng.uniform(-1, 1, (N, 3)))
        done = terminated | truncated
        if done.any():
            assert np.array_equal(info["_final_obs"], done)
            final = np.stack([info["final_obs"][i]["observation"] for i in np.flatnonzero(done)])
            assert not np.array_equal(final, obs["observation"][done])  # a fresh task
            return
    pytest.fail("no episode ended in 200 random steps")


def test_partial_reset_touches_only_the_masked_arms() -> None:
    vec = _vector(IDS[0], n_joints=3, start_within_rad=0.5)
    obs, _ = vec.reset(seed=0)
    mask = np.zeros(N, dtype=bool)
    mask[[1, 4]] = True
    again, info = vec.reset(options={"reset_mask": mask})
    for i in range(N):
        changed = not np.array_equal(obs["desired_goal"][i], again["desired_goal"][i])
        assert changed == mask[i]
    assert np.array_equal(info["_features_px"], mask)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"features": "image"},
        {"control": "position"},
        {"camera_jitter_m": 0.01},
        {"random_camera": True},
        {"camera_error_m": 0.005},
        {"focal_error_pct": 5.0},
    ],
)
def test_options_it_cannot_batch_say_what_to_use(kwargs) -> None:
    with pytest.raises(ValueError, match="vectorization_mode"):
        _vector(IDS[0], **kwargs)


def test_bad_actions_are_refused_by_name() -> None:
    vec = _vector(IDS[0], n_joints=3)
    vec.reset(seed=0)
    for bad in (np.zeros((N, 2)), np.full((N, 3), np.nan), np.zeros((N, 3), dtype=bool)):
        with pytest.raises(ValueError, match="actions"):
            vec.step(bad)


def test_batched_compute_reward_equals_the_single_env() -> None:
    vec = _vector(IDS[0], n_joints=3, reward="sparse")
    single = gym.make(IDS[0], n_joints=3, reward="sparse").unwrapped
    obs, _ = vec.reset(seed=0)
    achieved, desired = obs["achieved_goal"], obs["desired_goal"]
    np.testing.assert_array_equal(
        vec.unwrapped.compute_reward(achieved, desired, None),
        single.compute_reward(achieved, desired, None),
    )
