"""One ``pkm-gym bench`` session into a run folder: the folder checked (new, resumed or
replaced), the run's suites and a session entry written before any episode, every
episode streamed to ``episodes.jsonl``, then the report of whatever is recorded."""

from __future__ import annotations

import os
import signal
from datetime import datetime
from pathlib import Path

from pkm_gym.benchmarks.harness import (
    RunResult,
    check_controllers,
    machine_description,
    plan_run,
    run_plan,
)
from pkm_gym.benchmarks.records import EPISODES, read_records
from pkm_gym.benchmarks.report import write_report
from pkm_gym.benchmarks.run_folder import prepare_folder, write_run_info, write_suites
from pkm_gym.benchmarks.suites import Suite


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
    and ``force``); ValueError, with nothing written, for bad controllers, folders or
    resumed suites; OSError saying how to resume for a write that fails mid-run (the
    records so far stay)."""
    check_controllers(suites)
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
    except OSError as error:
        recorded = len(read_records(plan.path))
        raise OSError(
            f"cannot write {plan.path} ({error.strerror}); episodes recorded so far: {recorded}; "
            f"make room and resume with pkm-gym bench --resume {folder}"
        ) from error
    records = read_records(plan.path)
    if records:
        write_report(records, folder)
    stopped = result.stopped_by and signal.Signals(result.stopped_by).name
    write_run_info(
        folder,
        session
        | {
            "ran": result.ran,
            "wall_s": round(result.wall_s, 3),
            "status": f"stopped by {stopped}" if stopped else "complete",
            "finished": datetime.now().isoformat(timespec="milliseconds"),
        },
    )
    return result
