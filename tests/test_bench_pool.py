"""The local pool's worker deaths and errors, with runners that die on cue: a worker
that dies once has its episode run again; one that dies on it twice records it as
``worker_crashed``; an episode that raises stops the run with its traceback."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import pytest

from pkm_gym.benchmarks.analysis.report import summarise
from pkm_gym.benchmarks.harness.jobs import WORKER_CRASHED, JobRunner, plan_jobs
from pkm_gym.benchmarks.harness.local_pool import LocalPool
from pkm_gym.benchmarks.harness.suites import Suite
from pkm_gym.benchmarks.records import TIMING_FIELDS

SUITE = Suite(
    "pkm_gym/Puma560EyeToHand-v0",
    {"n_joints": 3, "start_within_rad": 0.3},
    (0, 1, 2, 3),
    controllers=("ibvs-goal",),
)


def _dying(marks: Path, suites: list[Suite]):
    """A runner whose process dies on seed 1 every time and on seed 2 the first time."""
    runner = JobRunner(suites)

    def run(job):
        seed = job[2]
        mark = marks / f"seed {seed} died"
        if seed == 1 or (seed == 2 and not mark.exists()):
            mark.touch()
            os._exit(3)
        return runner(job)

    return run


def _raising(suites: list[Suite]):
    def run(job):
        raise ArithmeticError(f"no episode {job}")

    return run


def _no_timing(record: dict) -> dict:
    return {k: v for k, v in record.items() if k not in TIMING_FIELDS}


@pytest.mark.slow
def test_dead_workers_retry_once_then_record_a_crash(tmp_path) -> None:
    jobs = plan_jobs([SUITE])
    with LocalPool([SUITE], 2, functools.partial(_dying, tmp_path)) as pool:
        records = {record["seed"]: record for record in pool.results(jobs)}
        processes = [worker.process for worker in pool.workers]
    assert sorted(records) == [0, 1, 2, 3]
    assert records[1]["failure"] == WORKER_CRASHED and not records[1]["success"]
    assert (tmp_path / "seed 2 died").exists()
    expected = JobRunner([SUITE])(jobs[2])
    assert _no_timing(records[2]) == _no_timing(expected)  # died once, ran again
    assert not any(process.is_alive() for process in processes)
    (row,) = summarise(list(records.values()))
    assert row["episodes"] == 4 and f"{WORKER_CRASHED} 1" in row["failures"]


def test_an_episode_that_raises_stops_the_run_with_its_traceback() -> None:
    pool = LocalPool([SUITE], 2, _raising)
    with pytest.raises(RuntimeError, match="ArithmeticError: no episode"), pool:
        processes = [worker.process for worker in pool.workers]
        list(pool.results(plan_jobs([SUITE])))
    assert not any(process.is_alive() for process in processes)
