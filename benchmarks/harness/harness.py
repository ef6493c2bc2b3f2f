"""The benchmark harness: every controller on every seeded task of a list of suites,
each episode appended to ``episodes.jsonl`` as it finishes, in-process, in a local
process pool or on Ray, with the same records for any number of workers and either
backend. Episodes already recorded are skipped (resume); Ctrl-C or SIGTERM stops the
workers and keeps every finished record."""

from __future__ import annotations

import os
import platform
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from tqdm import tqdm

from ..records import (
    RecordWriter,
    ordered,
    read_records,
    record_key,
    write_records,
)
from .batched import batchable, batched_results
from .episode import make_controller
from .jobs import Job, JobRunner, plan_jobs
from .suites import Suite, repeated_names

BACKENDS = ("local", "ray")
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Stopped(KeyboardInterrupt):
    """The run was stopped by signal ``signum`` (a KeyboardInterrupt: ``except
    Exception`` lets it through)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@dataclass(frozen=True)
class RunResult:
    """What a run did: jobs planned, already recorded (skipped), run now; wall time (s);
    the signal that stopped it, if one did."""

    planned: int
    recovered: int
    ran: int
    wall_s: float
    stopped_by: int | None = None

    @property
    def recorded(self) -> int:
        return self.recovered + self.ran


def check_controllers(suites: list[Suite]) -> None:
    """Build each controller once on each suite's env so that a bad env option, name,
    parameter or model file fails before any episode runs: ValueError naming the suite."""
    for suite in suites:
        try:
            env = suite.make_env()
            try:
                for spec in suite.specs:
                    make_controller(spec, env)
            finally:
                env.close()
        except (TypeError, ValueError) as error:
            # gym.make re-raises the env's TypeError with all its kwargs appended; the
            # env's own error is its cause.
            wrapped = isinstance(error, TypeError) and isinstance(error.__cause__, TypeError)
            raise ValueError(
                f"suite {suite.name!r}: {error.__cause__ if wrapped else error}"
            ) from error


def check_recorded(records: list[dict[str, Any]], suites: list[Suite], path: Path) -> None:
    """ValueError if a record of one of ``suites`` (by name) was made with another env
    or other kwargs: resuming would mix two task families under one name."""
    by_name = {suite.name: suite for suite in suites}
    for record in records:
        suite = by_name.get(record["suite"])
        if suite and (record["env"], record["env_kwargs"]) != (suite.env_id, suite.env_kwargs):
            raise ValueError(
                f"{path} holds suite {suite.name!r} as {record['env']} "
                f"{record['env_kwargs']}, not {suite.env_id} {suite.env_kwargs}; "
                "resume with the same suites, or write to another folder"
            )


@contextmanager
def _stop_on_signals() -> Iterator[None]:
    """SIGINT and SIGTERM raise ``Stopped`` (once: the clean-up that follows is not cut
    short by a second one); the previous handlers come back afterwards."""

    def stop(signum: int, frame: Any) -> None:
        for number in STOP_SIGNALS:
            signal.signal(number, signal.SIG_IGN)
        raise Stopped(signum)

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {number: signal.signal(number, stop) for number in STOP_SIGNALS}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


class _InProcess:
    """The one-worker backend: jobs run here, one after another."""

    def __init__(self, suites: list[Suite]) -> None:
        self.runner = JobRunner(suites)

    def __enter__(self) -> _InProcess:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.runner.close()

    def results(self, jobs: list[Job]) -> Iterator[dict[str, Any]]:
        return map(self.runner, jobs)


def _backend(
    suites: list[Suite], workers: int, backend: str, address: str | None
) -> AbstractContextManager[Any]:
    if backend == "ray":
        from .ray_backend import RayBackend

        return RayBackend(suites, address)
    if backend != "local":
        raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    if workers == 1:
        return _InProcess(suites)
    from .local_pool import LocalPool

    return LocalPool(suites, workers)


@dataclass(frozen=True)
class Plan:
    """The jobs of ``suites`` and those of them not yet recorded in ``path``."""

    suites: list[Suite]
    path: Path
    jobs: list[Job]
    todo: list[Job]


def plan_run(suites: list[Suite], path: Path) -> Plan:
    """The jobs of ``suites`` (unique names) left to run after those recorded in
    ``path`` (an ``episodes.jsonl``), checked against ``suites`` (``check_recorded``)."""
    repeated = repeated_names(suites)
    if repeated:
        raise ValueError(f"suite names must be unique; repeated: {repeated}")
    jobs = plan_jobs(suites)
    recorded = read_records(path)
    check_recorded(recorded, suites, path)
    done = {record_key(record) for record in recorded}
    return Plan(suites, path, jobs, [job for job in jobs if job not in done])


def run_plan(
    plan: Plan,
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    progress: bool = True,
    batch_policies: bool = False,
) -> RunResult:
    """Run the jobs left in ``plan``, appending each record to its file as the episode
    finishes; a run that completes leaves the file in job order (suite, controller,
    seed). ``workers`` (default: cores) is for the local backend; Ray runs on its
    cluster's CPUs. With ``batch_policies`` the learned policies run first, in this
    process, each on a whole suite in one native vector env (``batched``)."""
    start = time.perf_counter()
    ran, stopped_by = 0, None
    if plan.todo:
        batched, todo = _split_batched(plan) if batch_policies else ([], plan.todo)
        workers = max(1, min(workers or os.cpu_count() or 1, len(todo) or 1))
        with RecordWriter(plan.path) as writer, _stop_on_signals():
            try:
                for record in batched_results(plan.suites, batched):
                    writer.append(record)
                    ran += 1
                with _backend(plan.suites, workers, backend, address) as runner:
                    bar = tqdm(
                        total=len(plan.jobs),
                        initial=len(plan.jobs) - len(todo),
                        unit="ep",
                        smoothing=0.05,  # rate over the last ~20 episodes: a steady ETA
                        disable=not progress,
                    )
                    try:
                        for record in runner.results(todo):
                            writer.append(record)
                            ran += 1
                            bar.set_description(record["suite"], refresh=False)
                            bar.update()
                    finally:
                        bar.close()
            except Stopped as stop:
                stopped_by = stop.signum
        if stopped_by is None:
            write_records(plan.path, ordered(read_records(plan.path), plan.jobs))
    recovered = len(plan.jobs) - len(plan.todo)
    return RunResult(len(plan.jobs), recovered, ran, time.perf_counter() - start, stopped_by)


def _split_batched(plan: Plan) -> tuple[list[Job], list[Job]]:
    """The jobs left that can run batched, and the others."""
    by_name = {suite.name: suite for suite in plan.suites}
    can = {(name, spec): batchable(by_name[name], spec) for name, spec, _ in plan.todo}
    return (
        [job for job in plan.todo if can[job[:2]]],
        [job for job in plan.todo if not can[job[:2]]],
    )


def machine_description() -> str:
    return f"{platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores, " + (
        f"{platform.system()} {platform.release()}, Python {platform.python_version()}"
    )
