"""An episode that ends in a failure (the features left the image) is charged
``failure_reward``: by default 200 steps at the reward of a one-diagonal error, the
least any step in view earns, so that failing never pays; the single env, the vector
env, SB3's view of it and ``compute_reward`` (HER's relabelling) charge the same."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pkm_gym.envs.reward import FeatureReward
from pkm_gym.registry import MAX_EPISODE_STEPS

EYE_IN_HAND = "pkm_gym/Puma560EyeInHand-v0"
KWARGS = {"n_joints": 6, "reward": "log", "terminate_on_success": False}
#: Every joint at full speed one way: the landmarks leave the wrist camera's image.
AWAY = np.ones(6)


def failing_episode(**changes) -> tuple[gym.Env, list[tuple]]:
    """(env, steps): one eye-in-hand episode driven out of view, each step as (obs,
    reward, terminated, info)."""
    env = gym.make(EYE_IN_HAND, **{**KWARGS, **changes})
    env.reset(seed=3)
    steps = []
    for _ in range(MAX_EPISODE_STEPS):
        obs, reward, terminated, truncated, info = env.step(AWAY)
        steps.append((obs, reward, terminated, info))
        if terminated or truncated:
            break
    return env, steps


def test_the_failing_step_is_charged_200_steps_at_the_floor() -> None:
    env, steps = failing_episode()
    obs, reward, terminated, info = steps[-1]
    assert terminated and info["failure"] == "left_image" and len(steps) < 50
    reward_fn = env.unwrapped.reward_fn
    plain = reward_fn.from_rms_one(info["rms_px"])
    floor = reward_fn.from_rms_one(float(np.hypot(640, 480)))
    assert reward_fn.floor == floor < -1.0
    assert reward == pytest.approx(plain + MAX_EPISODE_STEPS * floor, rel=1e-6)
    # Failing is worse than any continuation in view: 200 steps at the floor.
    assert sum(step[1] for step in steps) < MAX_EPISODE_STEPS * floor
    for _, step_reward, _, _ in steps[:-1]:
        assert floor <= step_reward <= 0.0


def test_a_given_failure_reward_replaces_the_default_and_zero_adds_nothing() -> None:
    _, plain = failing_episode(failure_reward=0.0)
    _, given_ = failing_episode(failure_reward=-7.5)
    _, default = failing_episode()
    rewards = [[step[1] for step in steps] for steps in (plain, given_, default)]
    assert rewards[0][:-1] == rewards[1][:-1] == rewards[2][:-1]
    assert rewards[1][-1] == pytest.approx(rewards[0][-1] - 7.5, rel=1e-6)
    assert rewards[2][-1] < rewards[1][-1]


@pytest.mark.parametrize("value", [0.5, float("nan"), float("-inf")])
def test_a_positive_or_non_finite_failure_reward_is_refused(value: float) -> None:
    with pytest.raises(ValueError, match="failure_reward"):
        gym.make(EYE_IN_HAND, failure_reward=value)


def test_compute_reward_charges_the_failure_its_info_names() -> None:
    env, steps = failing_episode()
    base = env.unwrapped
    for obs, reward, _, info in steps:  # one transition, its own info
        again = base.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        assert float(again) == pytest.approx(reward, rel=1e-6, abs=1e-7)
    # As HER relabels: a batch with one info dict per transition.
    achieved = np.stack([step[0]["achieved_goal"] for step in steps])
    desired = np.stack([step[0]["desired_goal"] for step in steps])
    infos = np.array([step[3] for step in steps], dtype=object)
    batch = base.compute_reward(achieved, desired, infos)
    np.testing.assert_allclose(batch, [step[1] for step in steps], rtol=1e-6, atol=1e-7)
    assert batch[-1] < MAX_EPISODE_STEPS * base.reward_fn.floor
    plain = base.compute_reward(achieved, desired, None)
    assert plain[-1] > MAX_EPISODE_STEPS * base.reward_fn.floor
    uncharged, _ = failing_episode(failure_reward=0.0)
    np.testing.assert_array_equal(
        uncharged.unwrapped.compute_reward(achieved, desired, infos), plain
    )


def test_sb3_arms_report_the_failure_and_her_sees_the_charge() -> None:
    pytest.importorskip("stable_baselines3")
    from pkm_gym.envs.vector.sb3_vector import make_sb3_vector_env

    venv = make_sb3_vector_env(EYE_IN_HAND, 4, **KWARGS)
    venv.seed(3)
    venv.reset()
    for _ in range(MAX_EPISODE_STEPS):
        venv.step_async(np.tile(AWAY, (4, 1)))
        _, rewards, dones, infos = venv.step_wait()
        if dones.any():
            break
    done = np.flatnonzero(dones)
    assert len(done) and all(infos[i]["failure"] == "left_image" for i in done)
    last = [infos[i]["terminal_observation"] for i in done]
    achieved = np.stack([obs["achieved_goal"] for obs in last])
    desired = np.stack([obs["desired_goal"] for obs in last])
    infos_done = np.array([infos[i] for i in done], dtype=object)
    (relabelled,) = venv.env_method("compute_reward", achieved, desired, infos_done, indices=[0])
    np.testing.assert_allclose(relabelled, rewards[done], rtol=1e-6)
    assert (rewards[done] < MAX_EPISODE_STEPS * venv.vector.reward_fn.floor).all()


@settings(max_examples=200, deadline=None)
@given(
    kind=st.sampled_from(["dense", "sparse", "log"]),
    features=st.lists(st.floats(-1.0, 1.0, allow_nan=False), min_size=16, max_size=16),
)
def test_no_features_in_view_earn_less_than_the_floor(kind: str, features: list[float]) -> None:
    """Normalised features lie in [-1, 1] (clipped to the image), so no pair of feature
    sets is farther apart than a diagonal."""
    reward_fn = FeatureReward(kind, (640, 480), 4, 1.0)
    achieved, desired = np.array(features[:8]), np.array(features[8:])
    assert reward_fn(achieved, desired) >= reward_fn.floor - 1e-6


def test_her_as_the_tables_build_it_charges_a_relabelled_failure() -> None:
    """With the trainer's HER settings the relabelled reward of a failing transition
    (its goal replaced by what it achieved) keeps the charge: HER hands compute_reward
    the stored info (copy_info_dict), without which it sees an empty dict."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import HerReplayBuffer

    from pkm_gym.controllers.learning.hyperparameters import hyperparameters
    from pkm_gym.envs.vector.sb3_vector import make_sb3_vector_env

    for algo in ("sac", "sbx-sac", "sbx-tqc", "sbx-crossq"):
        assert hyperparameters(algo)["replay_buffer_kwargs"]["copy_info_dict"] is True, algo
    venv = make_sb3_vector_env(EYE_IN_HAND, 1, **KWARGS)
    venv.seed(3)
    floor = MAX_EPISODE_STEPS * venv.vector.reward_fn.floor
    relabelled = {}
    for copy_info_dict in (True, False):
        buffer = HerReplayBuffer(
            500,
            venv.observation_space,
            venv.action_space,
            env=venv,
            n_envs=1,
            **{
                **hyperparameters("sbx-sac")["replay_buffer_kwargs"],
                "copy_info_dict": copy_info_dict,
            },
        )
        obs = venv.reset()
        for _ in range(MAX_EPISODE_STEPS):
            venv.step_async(AWAY[None])
            next_obs, rewards, dones, infos = venv.step_wait()
            if dones[0]:  # as SB3 stores the last transition of an episode
                next_obs = {
                    key: value[None] for key, value in infos[0]["terminal_observation"].items()
                }
            buffer.add(obs, next_obs, AWAY[None], rewards, dones, infos)
            if dones[0]:
                break
            obs = next_obs
        assert infos[0]["failure"] == "left_image" and rewards[0] < floor
        last = buffer.pos - 1  # the failing transition
        samples = buffer._get_virtual_samples(np.array([last]), np.array([0]))
        relabelled[copy_info_dict] = float(samples.rewards[0, 0])
    # The last transition's only future goal is what it achieved: no error, the charge.
    assert relabelled[True] == pytest.approx(floor, rel=1e-6)
    assert relabelled[False] == pytest.approx(0.0, abs=1e-6)

    # A training checkpoint keeps each row's failure, so a resumed run relabels alike.
    from pkm_gym.controllers.learning.state.sb3_state import _buffer_state, _set_buffer

    buffer.copy_info_dict = True
    buffer.infos[last, 0] = {"failure": "left_image", "rms_px": 1.0}
    arrays: dict[str, np.ndarray] = {}
    record = _buffer_state(buffer, arrays)
    fresh = HerReplayBuffer(500, venv.observation_space, venv.action_space, env=venv, n_envs=1)
    fresh.copy_info_dict = True
    _set_buffer(fresh, record, arrays)
    kept = [info["failure"] for info in fresh.infos[: last + 1, 0]]
    assert kept == [None] * last + ["left_image"]


def test_a_model_runs_whatever_failure_reward_it_was_trained_with(tmp_path) -> None:
    """The charge changes rewards only, not what a policy sees or does."""
    import json

    from pkm_gym.controllers.models.training_env import check_training_env

    record = tmp_path / "training.json"
    record.write_text(
        json.dumps({"env_id": EYE_IN_HAND, "env_kwargs": {**KWARGS, "failure_reward": 0.0}})
    )
    check_training_env(record, gym.make(EYE_IN_HAND, **KWARGS))  # the default charge
    with pytest.raises(ValueError, match="n_joints"):
        check_training_env(record, gym.make(EYE_IN_HAND, **{**KWARGS, "n_joints": 3}))
