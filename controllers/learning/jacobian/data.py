"""The data of a learned-Jacobian fit (``jacobian_training``): random moves of the arms
of the native vector env, logged as a real arm and camera give them (joint angles q,
rad, before and after; the image features s, px, and which points were seen), from
resets seeded by the run's own stream; and the check of a fitted J against the
simulator's exact Jacobians at configurations of a stream of their own (analysis
only: it never feeds the fit)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

#: SeedSequence keys of the trainer's task streams: data, and the exact-Jacobian check.
TRAINING_KEY, CHECK_KEY = 0x4A4E4554, 0x4A434B  # "JNET", "JCK"


def training_seeds(seed: int, count: int) -> list[int]:
    """The vector-env reset seeds of training run ``seed``: 64-bit integers from its own
    SeedSequence stream (``TRAINING_KEY``), never a small evaluation seed in practice
    (the chance that one is below 2**32 is 2**-32 each)."""
    state = np.random.SeedSequence([TRAINING_KEY, seed]).generate_state(count, np.uint64)
    return [int(value) for value in state]


@dataclass(frozen=True)
class Moves:
    """Logged moves: joint angles before and after (M, n) rad, features before and after
    (M, 2k) px, and which feature coordinates were seen at both ends (M, 2k)."""

    q0: np.ndarray
    q1: np.ndarray
    s0: np.ndarray
    s1: np.ndarray
    seen: np.ndarray


def collect_moves(
    vector: gym.vector.VectorEnv, count: int, seeds: list[int], rng: np.random.Generator
) -> Moves:
    """``count`` random moves of the arms of ``vector`` (a ``PKMVectorEnv``, next-step
    autoreset): episodes restart from a reset seeded by the next of ``seeds`` whenever
    that many steps pass, and every transition into an autoreset is dropped."""
    env = vector.unwrapped
    n, num = env.n_joints, env.num_envs
    q0s, q1s, s0s, s1s, seens = [], [], [], [], []
    kept, seed_index = 0, 0
    steps_per_reset = env.max_episode_steps
    while kept < count:
        if seed_index >= len(seeds):
            raise ValueError("not enough seeds for the moves asked for")
        obs, info = vector.reset(seed=seeds[seed_index])
        seed_index += 1
        q, s = env.q[:, :n].copy(), info["features_px"].reshape(num, -1).copy()
        visible = _seen(info)
        resetting = np.zeros(num, dtype=bool)
        for _ in range(steps_per_reset):
            actions = rng.uniform(-1.0, 1.0, (num, n))
            obs, _, terminated, truncated, info = vector.step(actions)
            q_next = env.q[:, :n].copy()
            s_next = info["features_px"].reshape(num, -1).copy()
            visible_next = _seen(info)
            good = ~resetting
            q0s.append(q[good])
            q1s.append(q_next[good])
            s0s.append(s[good])
            s1s.append(s_next[good])
            seens.append((visible & visible_next)[good])
            kept += int(good.sum())
            q, s, visible = q_next, s_next, visible_next
            resetting = terminated | truncated
            if kept >= count:
                break
    return Moves(*(np.concatenate(part)[:count] for part in (q0s, q1s, s0s, s1s, seens)))


def _seen(info: dict[str, Any]) -> np.ndarray:
    """Per feature coordinate (M, 2k): the env saw the point (in front of the camera and
    inside the image: not ``info["hidden"]``)."""
    return np.repeat(~np.asarray(info["hidden"], dtype=bool), 2, axis=1)


def check_configurations(vector: gym.vector.VectorEnv, count: int, seed: int) -> np.ndarray:
    """``count`` task configurations (starts and goals, rad, all joints) from the check
    stream (``CHECK_KEY``), disjoint from the training stream."""
    env = vector.unwrapped
    q = []
    state = np.random.SeedSequence([CHECK_KEY, seed]).generate_state(count, np.uint64)
    for value in state:
        vector.reset(seed=int(value))
        q.extend([env.q_start.copy(), env.q_goal.copy()])
        if sum(len(batch) for batch in q) >= count:
            break
    return np.concatenate(q)[:count]


def exact_jacobians(vector: gym.vector.VectorEnv, q: np.ndarray) -> np.ndarray:
    """The simulator's exact Jacobians (M, 2k, n) px/rad at ``q`` (M, 6) rad: analysis."""
    env = vector.unwrapped
    n = env.n_joints
    return np.stack([env.sensor.jacobian(row, env._data)[:, :n] for row in q])


def relative_errors(estimate: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """|J_hat - J|_F / |J|_F per configuration."""
    difference = np.linalg.norm(estimate - exact, axis=(1, 2))
    return difference / np.linalg.norm(exact, axis=(1, 2))
