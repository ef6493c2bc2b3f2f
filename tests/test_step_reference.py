"""The single env's episodes are what they were: seeded random-action rollouts of 1,000
steps (resets included) against ``data/step_reference.npz``, recorded with the env of
the commit before the step path was made faster (a reference of what the env gives, so
that speed work changes no result)."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import pkm_gym  # noqa: F401  (registers the ids)

REFERENCE = Path(__file__).parent / "data" / "step_reference.npz"
#: ``failure_reward=0``: the reward the reference was recorded with, before a step that
#: ends in a failure was charged (tests/test_failure_reward.py checks the charge).
CASES = {
    "puma_eye_to_hand_noise": (
        "pkm_gym/Puma560EyeToHand-v0",
        {"pixel_noise": 0.5, "failure_reward": 0.0},
    ),
    "puma_eye_in_hand_3j": ("pkm_gym/Puma560EyeInHand-v0", {"n_joints": 3, "failure_reward": 0.0}),
}
STEPS = 1000
#: Normalised observation units (1e-6 is 3e-4 px on a 640 px image): MuJoCo's and
#: numpy's kernels may round differently on another CPU; equal bit for bit on the
#: recording one. A changed step (a lost reset, another noise draw) is off by far more.
TOLERANCE = 1e-6


def rollout(env_id: str, kwargs: dict) -> dict[str, np.ndarray]:
    """Observations, rewards, terminations, truncations of ``STEPS`` random actions
    from reset(seed=3), each episode's end followed by reset()."""
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(7)
    obs, _ = env.reset(seed=3)
    rows: dict[str, list] = {"observation": [], "desired_goal": [], "reward": [], "ends": []}
    for _ in range(STEPS):
        obs, reward, terminated, truncated, _ = env.step(
            rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        )
        rows["observation"].append(obs["observation"])
        rows["desired_goal"].append(obs["desired_goal"])
        rows["reward"].append(reward)
        rows["ends"].append((terminated, truncated))
        if terminated or truncated:
            env.reset()
    env.close()
    return {key: np.array(value) for key, value in rows.items()}


@pytest.mark.parametrize("name", sorted(CASES))
def test_seeded_rollouts_are_the_recorded_ones(name: str) -> None:
    reference = np.load(REFERENCE)
    got = rollout(*CASES[name])
    assert got["ends"].any(), "the rollout should end and reset some episodes"
    np.testing.assert_array_equal(got["ends"], reference[f"{name}/ends"])
    for key in ("observation", "desired_goal", "reward"):
        np.testing.assert_allclose(got[key], reference[f"{name}/{key}"], rtol=0, atol=TOLERANCE)
