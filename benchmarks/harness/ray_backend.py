"""The Ray backend: each episode a Ray task on a cluster (``ray.init(address=...)``,
or a local one), records streamed back as tasks finish. A task whose worker dies is
retried once by Ray, then recorded as ``worker_crashed``. Ray is an optional extra."""

from __future__ import annotations

import signal
import threading
import uuid
from collections import deque
from collections.abc import Iterator
from types import ModuleType, TracebackType
from typing import Any

from .jobs import Job, JobRunner, crash_record
from .suites import Suite

#: Tasks in flight per cluster CPU: enough to keep every CPU busy.
IN_FLIGHT_PER_CPU = 2

_RUNNERS: dict[str, JobRunner] = {}  # per Ray worker process: the current run's runner


def import_ray() -> ModuleType:
    """The ``ray`` module, or ValueError saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ValueError(
            "--backend ray needs Ray: pip install 'pkm-gym[ray]' (or pip install 'ray>=2.9')"
        ) from None
    return ray


def _run_job(run_id: str, suites: list[Suite], job: Job) -> dict[str, Any]:
    """The task body: ``job``'s record, with one env and controller cache per run."""
    if run_id not in _RUNNERS:
        for runner in _RUNNERS.values():
            runner.close()
        _RUNNERS.clear()
        _RUNNERS[run_id] = JobRunner(suites)
    return _RUNNERS[run_id](job)


class RayBackend:
    """Jobs of ``suites`` as Ray tasks; ``results(jobs)`` yields a record per job in
    completion order. Connects to ``address`` (None: a running cluster, else a local
    one), unless Ray is already initialised; leaving the context cancels what is left
    and shuts down what it started."""

    def __init__(self, suites: list[Suite], address: str | None = None) -> None:
        self.ray = import_ray()
        self.suites, self.address = suites, address
        self.started = False
        self.pending: dict[Any, Job] = {}

    def __enter__(self) -> RayBackend:
        ray = self.ray
        if not ray.is_initialized():
            kept = signal.getsignal(signal.SIGTERM)
            ray.init(address=self.address)
            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGTERM, kept)  # ray.init sets its own; the run's stays
            self.started = True
        self.task = ray.remote(num_cpus=1, max_retries=1)(_run_job)
        self.suites_ref = ray.put(self.suites)
        self.run_id = uuid.uuid4().hex
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        for ref in self.pending:
            self.ray.cancel(ref, force=True)
        self.pending.clear()
        if self.started:
            self.ray.shutdown()

    def results(self, jobs: list[Job]) -> Iterator[dict[str, Any]]:
        ray = self.ray
        queue = deque(jobs)
        limit = IN_FLIGHT_PER_CPU * max(1, int(ray.cluster_resources().get("CPU", 1)))
        by_name = {suite.name: suite for suite in self.suites}
        while queue or self.pending:
            while queue and len(self.pending) < limit:
                job = queue.popleft()
                self.pending[self.task.remote(self.run_id, self.suites_ref, job)] = job
            done, _ = ray.wait(list(self.pending), num_returns=1)
            for ref in done:
                job = self.pending.pop(ref)
                try:
                    record = ray.get(ref)
                except ray.exceptions.WorkerCrashedError:
                    name, spec, seed = job
                    record = crash_record(by_name[name], spec, seed)
                yield record
