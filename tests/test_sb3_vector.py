"""stable-baselines3 on the native vector env: PPO with VecNormalize and SAC with HER
learn through the adapter, and finished episodes carry their terminal observation."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO, SAC, HerReplayBuffer  # noqa: E402
from stable_baselines3.common.vec_env import VecNormalize  # noqa: E402

from pkm_gym.envs.vector.sb3_vector import make_sb3_vector_env  # noqa: E402

ENV_ID = "pkm_gym/Puma560EyeInHand-v0"


def test_finished_arms_carry_terminal_observations_and_restart() -> None:
    env = make_sb3_vector_env(ENV_ID, 8, n_joints=3)
    env.seed(0)
    obs = env.reset()
    rng = np.random.default_rng(0)
    for _ in range(250):
        env.step_async(rng.uniform(-1, 1, (8, 3)))
        obs, rewards, dones, infos = env.step_wait()
        assert rewards.dtype == np.float32 and obs["observation"].shape == (8, 15)
        for i in np.flatnonzero(dones):
            final = infos[i]["terminal_observation"]["observation"]
            assert final.shape == (15,) and not np.array_equal(final, obs["observation"][i])
            assert "TimeLimit.truncated" in infos[i]
        if dones.any():
            return
    pytest.fail("no episode ended in 250 random steps")


def test_ppo_with_vecnormalize_learns_on_batched_arms() -> None:
    env = VecNormalize(make_sb3_vector_env(ENV_ID, 16, n_joints=3), norm_reward=False)
    model = PPO("MultiInputPolicy", env, n_steps=16, batch_size=64, n_epochs=1, seed=0)
    model.learn(total_timesteps=512)
    assert model.num_timesteps >= 512
    assert env.obs_rms["observation"].count > 500  # statistics came from the batch


@pytest.mark.slow
def test_sac_with_her_learns_on_batched_arms() -> None:
    env = make_sb3_vector_env(
        "pkm_gym/Puma560EyeToHand-v0", 4, n_joints=3, reward="sparse", max_episode_steps=20
    )
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        learning_starts=200,
        batch_size=32,
        seed=0,
    )
    model.learn(total_timesteps=400)
    assert model.replay_buffer.size() > 0
    assert model.num_timesteps >= 400
