"""The native vector env beside ``gymnasium.vector.SyncVectorEnv`` over the same ids:
info layouts, autoreset modes, seeds, reset masks and options, attribute access, and
the deliberate differences its module doc lists; and the single env under Gymnasium's
determinism, pickle and spec checks."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import pkm_gym  # noqa: F401  (registers the ids)

ENV_ID = "pkm_gym/Puma560EyeToHand-v0"


def _native(num_envs: int = 3, **kwargs) -> gym.vector.VectorEnv:
    return gym.make_vec(
        ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
    )


def test_a_batch_seed_draws_the_tasks_it_always_drew() -> None:
    # Pinned from the batch sampling as it stood before the Sync parity work: one seed,
    # one generator for the batch, next-step autoreset after 4 steps (rad).
    vec = _native(n_joints=3, max_episode_steps=4).unwrapped
    vec.reset(seed=11)
    goals = [vec.q_goal[:, :3].copy()]
    for step in range(10):
        vec.step(np.zeros((3, 3)))
        if step in (4, 9):
            goals.append(vec.q_goal[:, :3].copy())
    pinned = [
        [
            [-0.819467799892, -1.13916362581, 0.323432767784],
            [-2.399224110377, -3.315445487897, 3.68349438968],
            [0.909486619228, -2.629628587392, -0.135238937174],
        ],
        [
            [-2.311296855438, -1.280974852151, 3.75448339677],
            [2.785838632424, -3.248334432685, 0.365906524821],
            [1.711268379681, -0.706663235074, -0.107142890007],
        ],
        [
            [-0.474112514875, -1.319907632771, 2.387671622908],
            [-0.89314856766, -0.393432174273, 1.027899469883],
            [1.366543874519, -1.289947771235, 2.904127288594],
        ],
    ]
    np.testing.assert_allclose(goals, pinned, rtol=0.0, atol=1e-11)
    first_starts = [
        [-0.257358153095, -0.284158431579, -0.377096884641],
        [-2.185044734165, -3.420450487508, 3.611775561302],
        [-0.041341165842, -1.951378890646, -0.015923640315],
    ]
    again = _native(n_joints=3).unwrapped
    again.reset(seed=11)
    np.testing.assert_allclose(again.q_start[:, :3], first_starts, rtol=0.0, atol=1e-11)
    np.testing.assert_allclose(again.q_goal[:, :3], pinned[0], rtol=0.0, atol=1e-11)
