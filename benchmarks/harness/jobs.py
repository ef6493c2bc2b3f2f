"""Benchmark jobs: (suite name, controller spec, seed), each run into one episode
record; a runner keeps one env per suite and one controller per suite and spec."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym

from ..records import Key
from .episode import make_controller, run_episode
from .suites import Suite

Job = Key  # (suite name, controller spec, seed)

WORKER_CRASHED = "worker_crashed"


def plan_jobs(suites: list[Suite]) -> list[Job]:
    """Every (suite, controller, seed), suite by suite, controller by controller."""
    return [
        (suite.name, spec, seed) for suite in suites for spec in suite.specs for seed in suite.seeds
    ]


def header(suite: Suite, spec: str, seed: int) -> dict[str, Any]:
    """The key fields of a record: env, kwargs, suite name, controller spec, seed. An
    infinite kwarg (``start_within_rad = inf`` in TOML, the whole joint ranges) is written
    as null, which means the same in Python and keeps the file strict JSON."""
    kwargs = {
        key: None if isinstance(value, float) and math.isinf(value) else value
        for key, value in suite.env_kwargs.items()
    }
    return {
        "env": suite.env_id,
        "env_kwargs": kwargs,
        "suite": suite.name,
        "controller": spec,
        "seed": seed,
    }


def crash_record(suite: Suite, spec: str, seed: int) -> dict[str, Any]:
    """The record of an episode whose worker died twice while running it."""
    return header(suite, spec, seed) | {
        "success": False,
        "iterations": 0,
        "final_px": None,
        "joint_path_rad": None,
        "failure": WORKER_CRASHED,
        "wall_ms_per_step": None,
        "act_ms_per_step": None,
        "env_ms_per_step": None,
        "privileged_ms_per_step": None,
        "errors_px": [],
        "phases": [],
        "jacobian_cosines": None,
        "events": [],
        "steps": None,
    }


class JobRunner:
    """Runs jobs of ``suites`` (by name); the first seed of each suite keeps its
    tangents for the Jacobian-tracking plot."""

    def __init__(self, suites: list[Suite]) -> None:
        self.suites = {suite.name: suite for suite in suites}
        self.envs: dict[str, gym.Env] = {}
        self.controllers: dict[tuple[str, str], Any] = {}

    def __call__(self, job: Job) -> dict[str, Any]:
        name, spec, seed = job
        suite = self.suites[name]
        if name not in self.envs:
            self.envs[name] = suite.make_env()
        env = self.envs[name]
        if (name, spec) not in self.controllers:
            self.controllers[name, spec] = make_controller(spec, env)
        record = run_episode(
            env, self.controllers[name, spec], seed, keep_tangents=seed == suite.seeds[0]
        )
        return header(suite, spec, seed) | record

    def close(self) -> None:
        for env in self.envs.values():
            env.close()
        self.envs.clear()
        self.controllers.clear()
