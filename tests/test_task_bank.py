"""Tasks drawn in bulk (pkm_gym.tasks.task_bank): viewable by MuJoCo's own checks, the single
env's tasks in distribution, reproducible, taken from the bank in draw order; and the
vector env's autoresets drawing from it."""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
import pytest

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym.tasks import pose, unoccluded
from pkm_gym.tasks.task_bank import TaskBank, draw_tasks

PUMA_EYE_TO_HAND = "pkm_gym/Puma560EyeToHand-v0"
PUMA_EYE_IN_HAND = "pkm_gym/Puma560EyeInHand-v0"


def _vector(env_id: str, num_envs: int = 4, **kwargs):
    return gym.make_vec(
        env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
    ).unwrapped


def _draw(vec, rng, count):
    args = (vec.task, vec.sensor, vec._sight, vec._data)
    return draw_tasks(*args, rng, count, vec.options.start_within_rad)


@pytest.mark.parametrize("env_id", [PUMA_EYE_TO_HAND, PUMA_EYE_IN_HAND])
def test_drawn_tasks_pass_the_single_envs_checks(env_id) -> None:
    vec = _vector(env_id, n_joints=6)
    spec, sensor, data = vec.task, vec.sensor, vec._data
    starts, goals = _draw(vec, np.random.default_rng(0), 30)
    assert len(goals) >= 30 and starts.shape == goals.shape
    held = np.setdiff1d(np.arange(goals.shape[1]), spec.active)
    for q in np.concatenate([starts, goals]):
        pose(sensor.model, data, q)  # MuJoCo's poses, MuJoCo's rays
        origin = data.cam_xpos[sensor.cam_id]
        assert origin[2] >= spec.min_camera_height
        assert sensor.in_view(data, spec.margin_px, spec.min_depth, spec.max_depth)
        points = data.site_xpos[sensor.site_ids]
        hidden = sensor.points.hidden_groups
        assert np.all(unoccluded(sensor.model, data, origin, points, 0.02, hidden))
        np.testing.assert_array_equal(q[held], np.array(spec.held_q)[held])
        assert np.all(q >= np.array(spec.q_low)) and np.all(q <= np.array(spec.q_high))
    assert np.abs(starts - goals).max() <= vec.options.start_within_rad


def test_the_same_generator_state_gives_the_same_tasks_in_bank_order() -> None:
    vec = _vector(PUMA_EYE_TO_HAND, n_joints=3)
    starts, goals = _draw(vec, np.random.default_rng(5), 12)
    bank = TaskBank(vec.task, vec.sensor, vec._sight, vec._data, 12, 1.0)
    rng = np.random.default_rng(5)
    taken = [bank.take(count, rng) for count in (4, 1, 7)]
    np.testing.assert_array_equal(np.concatenate([t[0] for t in taken]), starts[:12])
    np.testing.assert_array_equal(np.concatenate([t[1] for t in taken]), goals[:12])
    assert len(bank) == len(goals) - 12
    bank.clear()
    assert len(bank) == 0


def _ks_statistic(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sample Kolmogorov-Smirnov statistic: the largest gap of the empirical CDFs."""
    grid = np.sort(np.concatenate([a, b]))
    cdf_a = np.searchsorted(np.sort(a), grid, side="right") / len(a)
    cdf_b = np.searchsorted(np.sort(b), grid, side="right") / len(b)
    return float(np.abs(cdf_a - cdf_b).max())


def test_drawn_tasks_follow_the_single_envs_distribution() -> None:
    # Each controlled joint's goal and start-goal offset, 300 bank tasks against 300
    # single-env resets: the two-sample KS statistic under its 0.1 % critical value,
    # c(a) sqrt((n + m) / (n m)) with c(a) = sqrt(-ln(a / 2) / 2) (Smirnov's asymptotic
    # bound, e.g. https://en.wikipedia.org/wiki/Kolmogorov%E2%80%93Smirnov_test).
    n, alpha = 300, 1e-3
    vec = _vector(PUMA_EYE_TO_HAND, n_joints=3)
    starts, goals = _draw(vec, np.random.default_rng(1), n)
    starts, goals = starts[:n], goals[:n]
    single = gym.make(PUMA_EYE_TO_HAND, n_joints=3).unwrapped
    single_goals, single_starts = [], []
    for seed in range(n):
        single.reset(seed=seed)
        single_goals.append(single.q_goal.copy())
        single_starts.append(single.data.qpos[: len(single.q_goal)].copy())
    single_goals, single_starts = np.array(single_goals), np.array(single_starts)
    critical = np.sqrt(-np.log(alpha / 2) / 2) * np.sqrt(2 / n)
    for joint in range(3):
        assert _ks_statistic(goals[:, joint], single_goals[:, joint]) < critical
        offsets = (starts - goals)[:, joint], (single_starts - single_goals)[:, joint]
        assert _ks_statistic(*offsets) < critical
    # and it tells starts within 1 rad from starts within 0.5 rad
    narrow = np.random.default_rng(2).uniform(-0.5, 0.5, n)
    assert _ks_statistic((starts - goals)[:, 0], narrow) > critical


def _autoreset_goals(vec, seed: int, steps: int) -> list[np.ndarray]:
    vec.reset(seed=seed)
    rng = np.random.default_rng(0)
    goals = []
    for _ in range(steps):
        vec.step(rng.uniform(-1, 1, (vec.num_envs, vec.n_joints)))
        goals.append(vec.q_goal.copy())
    return goals


def test_vector_autoresets_are_reproducible_and_drawn_from_the_bank() -> None:
    first = _vector(PUMA_EYE_IN_HAND, n_joints=3, max_episode_steps=5)
    second = _vector(PUMA_EYE_IN_HAND, n_joints=3, max_episode_steps=5)
    goals = _autoreset_goals(first, 9, 30)
    np.testing.assert_array_equal(goals, _autoreset_goals(second, 9, 30))
    np.testing.assert_array_equal(goals, _autoreset_goals(first, 9, 30))  # reseeded: same
    assert len({tuple(row) for step in goals for row in step}) > 4 * first.num_envs
    # the first autoreset's tasks are the first of a bank drawn after the reset's tasks
    third = _vector(PUMA_EYE_IN_HAND, n_joints=3, max_episode_steps=1)
    third.reset(seed=4)
    third.step(np.zeros((4, 3)))  # every arm truncated
    rng = copy.deepcopy(third._rng)
    third.step(np.zeros((4, 3)))  # next-step autoreset of every arm: tasks first
    starts, goals = _draw(third, rng, third.num_envs)
    np.testing.assert_array_equal(third.q_goal, goals[:4])
    np.testing.assert_array_equal(third.q_start, starts[:4])
