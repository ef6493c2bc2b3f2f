"""The benchmark harness: every controller on every seeded task of a suite, in a process
pool, with the same results for any number of workers."""

from __future__ import annotations

import json
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import gymnasium as gym
from pkm_gym.benchmarks.episode import make_controller, run_episode
from pkm_gym.benchmarks.suites import Suite
from tqdm import tqdm

from pkm_gym.atomic_files import write_text_atomic

Job = tuple[int, str, int]  # (suite index, controller spec, seed)

_SUITES: list[Suite] = []
_ENVS: dict[int, gym.Env] = {}
_CONTROLLERS: dict[tuple[int, str], Any] = {}


def _init_worker(suites: list[Suite]) -> None:
    global _SUITES
    _SUITES = suites
    _ENVS.clear()
    _CONTROLLERS.clear()


def _run_job(job: Job) -> dict[str, Any]:
    index, spec, seed = job
    suite = _SUITES[index]
    if index not in _ENVS:
        _ENVS[index] = suite.make_env()
    env = _ENVS[index]
    if (index, spec) not in _CONTROLLERS:
        _CONTROLLERS[index, spec] = make_controller(spec, env)
    record = run_episode(env, _CONTROLLERS[index, spec], seed, keep_tangents=seed == suite.seeds[0])
    return {
        "env": suite.env_id,
        "env_kwargs": suite.env_kwargs,
        "suite": suite.label,
        "controller": spec,
        "seed": seed,
        **record,
    }


def check_controllers(suites: list[Suite], specs: list[str]) -> None:
    """Build each controller once on each suite's env so that a bad name, parameter or
    model file fails before any episode runs."""
    for suite in suites:
        env = suite.make_env()
        for spec in [*specs, *suite.extra_controllers]:
            make_controller(spec, env)
        env.close()


def run_benchmark(
    suites: list[Suite],
    specs: list[str],
    workers: int | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Episode records for every (suite, controller, seed), in that order; each suite
    also runs its own ``extra_controllers``."""
    check_controllers(suites, specs)
    jobs: list[Job] = [
        (index, spec, seed)
        for index, suite in enumerate(suites)
        for spec in [*specs, *suite.extra_controllers]
        for seed in suite.seeds
    ]
    workers = max(1, min(workers or os.cpu_count() or 1, len(jobs)))
    bar = tqdm(total=len(jobs), desc="episodes", unit="ep", disable=not progress)
    records: list[dict[str, Any]] = []
    if workers == 1:
        _init_worker(suites)
        for job in jobs:
            records.append(_run_job(job))
            bar.update()
    else:
        # spawn: no GL context or MuJoCo state is inherited by the workers
        with ProcessPoolExecutor(
            workers, mp_context=get_context("spawn"), initializer=_init_worker, initargs=(suites,)
        ) as pool:
            for record in pool.map(_run_job, jobs, chunksize=max(1, len(jobs) // (8 * workers))):
                records.append(record)
                bar.update()
    bar.close()
    return records


def write_episodes(records: list[dict[str, Any]], path: Path) -> None:
    write_text_atomic(path, "".join(json.dumps(record) + "\n" for record in records))


def machine_description() -> str:
    return f"{platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores, " + (
        f"{platform.system()} {platform.release()}, Python {platform.python_version()}"
    )


def write_run_info(
    path: Path, suites: list[Suite], specs: list[str], workers: int, wall_s: float
) -> None:
    info = {
        "suites": [asdict(suite) | {"label": suite.label} for suite in suites],
        "controllers": specs,
        "workers": workers,
        "wall_s": wall_s,
        "machine": machine_description(),
        "finished": time.strftime("%Y-%m-%d %H:%M:%S"),
    }
    write_text_atomic(path, json.dumps(info, indent=2) + "\n")
