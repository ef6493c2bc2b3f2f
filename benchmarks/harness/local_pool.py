"""The local backend: episodes on worker processes that inherit no GL context or MuJoCo
state, each sent its jobs one at a time with one queued behind, so records arrive as
episodes finish. On Linux the workers are forked from a fork server that has imported
the episode code once (``PRELOAD``; ``start_fork_server`` starts it early, so that its
imports overlap with the caller's own); elsewhere each is spawned and imports it. A
worker that dies has its episode retried once on a fresh worker, then recorded as
``worker_crashed``; workers die with the parent (Linux: PR_SET_PDEATHSIG, the fork
server exiting with the parent; elsewhere when the parent's end of their pipe closes)."""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import traceback
from collections import deque
from collections.abc import Callable, Generator, Iterator
from multiprocessing import forkserver, get_context
from multiprocessing.connection import Connection, wait
from multiprocessing.context import BaseContext
from types import TracebackType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the episode code is imported by the workers (PRELOAD), not here
    from .jobs import Job
    from .suites import Suite

#: Jobs sent to a worker ahead of the one it runs: no idle gap between episodes.
QUEUED = 2
READY = "ready"
#: What the fork server imports before it forks a worker: the envs and controllers.
PRELOAD = ["pkm_gym.benchmarks.harness.local_pool", "pkm_gym.benchmarks.harness.jobs"]
#: A fork server on Linux; spawn elsewhere (on macOS a fork of a process that has
#: imported numpy is unsafe).
START_METHOD = "forkserver" if sys.platform.startswith("linux") else "spawn"
_PR_SET_PDEATHSIG = 1

RunnerFactory = Callable[[list["Suite"]], Callable[["Job"], dict[str, Any]]]


def _context() -> BaseContext:
    """The workers' multiprocessing context, the fork server's preload set."""
    context = get_context(START_METHOD)
    if START_METHOD == "forkserver":
        context.set_forkserver_preload(PRELOAD)  # no effect once the server runs
    return context


def start_fork_server() -> None:
    """Start the fork server now (Linux; nothing elsewhere), so that it imports the
    episode code (``PRELOAD``, a second or more) while the caller does its own start; it
    serves every pool of this process and exits with it."""
    _context()
    if START_METHOD == "forkserver":
        forkserver.ensure_running()


def _die_with(parent: int) -> None:
    """Have the kernel kill this process when its own parent (``parent``, or the fork
    server, which exits with ``parent``) dies (Linux), and exit now if ``parent`` is
    gone already."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    try:
        os.kill(parent, 0)
    except ProcessLookupError:
        os._exit(1)


def _serve(
    connection: Connection, suites: list[Suite], parent: int, factory: RunnerFactory
) -> None:
    """A worker: run each job received, send back ("record", record) or ("error",
    traceback); stop when the parent's end closes. Ctrl-C is the parent's to handle."""
    _die_with(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    run = factory(suites)
    connection.send(READY)
    while True:
        try:
            job = connection.recv()
        except EOFError:
            return
        try:
            message = ("record", run(job))
        except Exception:
            message = ("error", f"episode {job} raised:\n{traceback.format_exc()}")
        try:
            connection.send(message)
        except OSError:
            return


class _Worker:
    """A worker process, our end of its pipe, and the jobs sent to it, oldest (the one
    it runs) first."""

    def __init__(self, suites: list[Suite], factory: RunnerFactory) -> None:
        context = _context()
        self.connection, theirs = context.Pipe()
        self.process = context.Process(
            target=_serve, args=(theirs, suites, os.getpid(), factory), daemon=True
        )
        self.process.start()
        theirs.close()
        self.jobs: deque[Job] = deque()

    def await_ready(self) -> None:
        try:
            message = self.connection.recv()
        except EOFError:
            message = None
        if message != READY:
            self.process.join()
            raise RuntimeError(
                f"a benchmark worker failed to start (exit code {self.process.exitcode})"
            )

    def stop(self) -> None:
        self.connection.close()
        if self.process.is_alive():
            self.process.kill()
        self.process.join()


class LocalPool:
    """``workers`` processes running the jobs of ``suites``; ``results(jobs)`` yields a
    record per job, in completion order. Use as a context manager: leaving it kills the
    workers, however the block ends."""

    def __init__(
        self, suites: list[Suite], workers: int, factory: RunnerFactory | None = None
    ) -> None:
        if factory is None:
            from .jobs import JobRunner

            factory = JobRunner
        self.suites, self.count, self.factory = suites, workers, factory
        self.workers: list[_Worker] = []

    def __enter__(self) -> LocalPool:
        try:
            for _ in range(self.count):
                self.workers.append(_Worker(self.suites, self.factory))
            for worker in self.workers:
                worker.await_ready()
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        for worker in self.workers:
            worker.stop()
        self.workers = []

    def results(self, jobs: list[Job]) -> Iterator[dict[str, Any]]:
        queue = deque(jobs)
        retried: set[Job] = set()
        for worker in self.workers:
            self._feed(worker, queue)
        while any(worker.jobs for worker in self.workers):
            handles = {w.connection: w for w in self.workers if w.jobs}
            handles |= {w.process.sentinel: w for w in handles.values()}
            for worker in dict.fromkeys(handles[ready] for ready in wait(list(handles))):
                alive = yield from self._receive(worker)
                if alive:
                    self._feed(worker, queue)
                    continue
                yield from self._recover(worker, queue, retried)

    def _receive(self, worker: _Worker) -> Generator[dict[str, Any], None, bool]:
        """Yield the records ``worker`` has sent; False once its pipe has closed."""
        while worker.connection.poll():
            try:
                kind, payload = worker.connection.recv()
            except (EOFError, OSError):
                return False
            if kind == "error":
                raise RuntimeError(payload)
            worker.jobs.popleft()
            yield payload
        return worker.process.is_alive()

    def _recover(
        self, dead: _Worker, queue: deque[Job], retried: set[Job]
    ) -> Iterator[dict[str, Any]]:
        """Requeue a dead worker's jobs, its running one once only, and replace it."""
        dead.stop()
        running = dead.jobs.popleft() if dead.jobs else None  # None: it died between jobs
        queue.extendleft(reversed(dead.jobs))
        if running in retried:
            from .jobs import crash_record

            name, spec, seed = running
            yield crash_record(next(s for s in self.suites if s.name == name), spec, seed)
        elif running is not None:
            retried.add(running)
            queue.appendleft(running)
        index = self.workers.index(dead)
        if queue:
            fresh = _Worker(self.suites, self.factory)
            self.workers[index] = fresh
            fresh.await_ready()
            self._feed(fresh, queue)
        else:
            del self.workers[index]

    @staticmethod
    def _feed(worker: _Worker, queue: deque[Job]) -> None:
        while queue and len(worker.jobs) < QUEUED:
            job = queue.popleft()
            worker.jobs.append(job)
            try:
                worker.connection.send(job)
            except OSError:
                return  # it died: the next wait sees it
