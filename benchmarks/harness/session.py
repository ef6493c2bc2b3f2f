"""One ``pkm-gym bench`` session into a run folder: the folder checked (new, resumed or
replaced), the run's suites and a session entry written before any episode, every
episode streamed to ``episodes.jsonl``, then the report of whatever is recorded."""

from __future__ import annotations

import os
import signal
from contextlib import suppress
from dataclasses import replace
from datetime import datetime
from pathlib import Path
from typing import Any

from ..analysis.report import write_report
from ..records import EPISODES, Key, read_records, record_key
from .harness import (
    Plan,
    RunResult,
    check_controllers,
    machine_description,
    plan_run,
    run_plan,
)
from .run_folder import (
    prepare_folder,
    run_lock,
    write_run_info,
    write_suites,
)
from .suites import Suite


def bench(
    folder: Path,
    suites: list[Suite],
    resume: bool = False,
    force: bool = False,
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    progress: bool = True,
    batch_policies: bool = False,
) -> RunResult:
    """Run ``suites`` into ``folder`` (see ``run_folder.prepare_folder`` for ``resume``
    and ``force``), holding its lock (``run_folder.run_lock``) throughout; ValueError,
    with nothing written, for bad controllers, folders, resumed suites or a folder
    another session is writing; OSError saying how to resume for a write that fails
    mid-run (the records so far stay). The result counts what ``episodes.jsonl`` holds:
    ``ran`` is the planned episodes recorded there less those recorded before."""
    check_controllers(suites)
    with run_lock(folder):
        prepare_folder(folder, resume, force)
        plan = plan_run(suites, folder / EPISODES)
        write_suites(folder, suites)
        session = {
            "started": datetime.now().isoformat(timespec="milliseconds"),
            "backend": backend,
            "workers": (workers or os.cpu_count()) if backend == "local" else None,
            "machine": machine_description(),
            "planned": len(plan.jobs),
            "recovered": len(plan.jobs) - len(plan.todo),
        }
        write_run_info(folder, session)
        try:
            result = run_plan(plan, workers, backend, address, progress, batch_policies)
        except BaseException as error:
            with suppress(ValueError):  # a full disk may refuse run.json too
                _ended(folder, session, f"failed: {str(error) or type(error).__name__}")
            if not isinstance(error, OSError):
                raise
            raise OSError(
                f"cannot write {plan.path} ({error.strerror}); episodes recorded so far: "
                f"{len(_planned(plan))}; make room and resume with pkm-gym bench --resume "
                f"{folder}"
            ) from error
        held = _planned(plan)
        result = replace(result, ran=len(held) - result.recovered)
        records = read_records(plan.path)
        if records:
            write_report(records, folder)
        stopped = result.stopped_by and signal.Signals(result.stopped_by).name
        status = f"stopped by {stopped}" if stopped else "complete"
        _ended(folder, session | {"ran": result.ran, "wall_s": round(result.wall_s, 3)}, status)
    return result


def _planned(plan: Plan) -> set[Key]:
    """The keys of ``plan``'s jobs that its ``episodes.jsonl`` holds."""
    return {record_key(record) for record in read_records(plan.path)} & set(plan.jobs)


def _ended(folder: Path, session: dict[str, Any], status: str) -> None:
    """``session``'s entry in run.json with how it ended and when."""
    finished = datetime.now().isoformat(timespec="milliseconds")
    write_run_info(folder, session | {"status": status, "finished": finished})
