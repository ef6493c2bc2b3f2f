"""Learned policies scored on a whole suite in one native vector env: every seed's task
(the single env's ``reset(seed)``) becomes one arm, all arms step together, and each
arm's episode gives the record the per-episode path gives (``episode.Episode``): the
same outcomes and iterations, continuous figures equal to float32 rounding (a network
rounds differently on a batch than on one observation), and the wall time per step is
the batch's time shared among the arms. These records carry no step log (``steps``):
replaying one through the single policy would not give its actions bit for bit."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np

from .episode import final_pose_error, make_controller
from .jobs import Job, header
from .suites import Suite


def batchable(suite: Suite, spec: str) -> bool:
    """Whether ``spec`` on ``suite`` can run batched: a memoryless learned policy
    (``sb3:``) on options the native vector env takes."""
    if not spec.startswith("sb3:"):
        return False
    try:
        gym.make_vec(
            suite.env_id, num_envs=1, vectorization_mode="vector_entry_point", **suite.env_kwargs
        ).close()
    except ValueError:
        return False
    return True


def run_batched(suite: Suite, spec: str, seeds: list[int]) -> list[dict[str, Any]]:
    """The records of ``spec`` on ``seeds`` of ``suite``, one vector env arm per seed."""
    env = suite.make_env()
    controller = make_controller(spec, env)
    starts, goals = [], []
    for seed in seeds:
        env.reset(seed=seed)
        starts.append(env.unwrapped.data.qpos.copy())
        goals.append(env.unwrapped.q_goal.copy())
    steps = env.spec.max_episode_steps
    vector = gym.make_vec(
        suite.env_id,
        num_envs=len(seeds),
        vectorization_mode="vector_entry_point",
        max_episode_steps=steps,
        **suite.env_kwargs,
    )
    obs, info = vector.reset(options={"q_init": np.array(starts), "q_goal": np.array(goals)})
    episodes = [_Arm(float(rms)) for rms in info["rms_px"]]
    active = vector.unwrapped.task.active
    running = np.ones(len(seeds), dtype=bool)
    final_q = np.array(starts)
    while running.any():
        start = time.perf_counter()
        actions = controller.act_batch(obs)
        q_before = vector.unwrapped.q[:, list(active)].copy()
        obs, _, terminated, truncated, info = vector.step(actions)
        seconds = (time.perf_counter() - start) / running.sum()
        moved = np.linalg.norm(vector.unwrapped.q[:, list(active)] - q_before, axis=1)
        for i in np.flatnonzero(running):
            episodes[i].advance(info, i, float(moved[i]), seconds, controller.phase)
        final_q[running] = vector.unwrapped.q[running]  # before a finished arm's autoreset
        running &= ~(terminated | truncated)
    vector.close()
    pose_of = env.unwrapped.pose_error_between
    poses = [pose_of(q, goal) for q, goal in zip(final_q, goals, strict=True)]
    env.close()
    return [
        header(suite, spec, seed) | arm.record(controller) | final_pose_error(pose)
        for seed, arm, pose in zip(seeds, episodes, poses, strict=True)
    ]


class _Arm:
    """One arm's episode as it runs (what ``episode.Episode`` keeps)."""

    def __init__(self, first_error_px: float) -> None:
        self.errors, self.phases = [first_error_px], []
        self.path_length, self.seconds, self.iterations = 0.0, 0.0, 0
        self.success, self.failure = False, None

    def advance(self, info: dict[str, Any], i: int, moved: float, seconds: float, phase: str):
        self.iterations += 1
        self.errors.append(float(info["rms_px"][i]))
        self.phases.append(phase)
        self.path_length += moved
        self.seconds += seconds
        self.success, self.failure = bool(info["is_success"][i]), info["failure"][i]

    def record(self, controller: Any) -> dict[str, Any]:
        return {
            "success": self.success,
            "iterations": self.iterations,
            "final_px": self.errors[-1],
            "joint_path_rad": self.path_length,
            "failure": self.failure or (None if self.success else "timeout"),
            "wall_ms_per_step": 1000.0 * self.seconds / max(self.iterations, 1),
            "act_ms_per_step": None,  # the batch's policy and env steps are timed together
            "env_ms_per_step": None,
            "privileged_ms_per_step": None,
            "steps": None,  # no step log: a batch rounds unlike the single policy replayed
            "errors_px": self.errors,
            "phases": self.phases,
            "jacobian_cosines": None,
            "events": [list(event) for event in controller.events],
        }


def batched_results(suites: list[Suite], jobs: list[Job]) -> Iterator[dict[str, Any]]:
    """Records of the ``jobs`` (all batchable), one vector env per (suite, spec)."""
    by_name = {suite.name: suite for suite in suites}
    groups: dict[tuple[str, str], list[int]] = {}
    for name, spec, seed in jobs:
        groups.setdefault((name, spec), []).append(seed)
    for (name, spec), seeds in groups.items():
        yield from run_batched(by_name[name], spec, seeds)
