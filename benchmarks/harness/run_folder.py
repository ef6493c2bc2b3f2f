"""The folder of a benchmark run: ``episodes.jsonl``, the run's suites
(``suites.toml``), ``run.json`` and the report. A non-empty folder is used only when it
holds a run of this tool: resumed, or replaced on request; everything is written
inside it, by one session at a time (``run_lock``)."""

from __future__ import annotations

import json
import os
import socket
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from pkm_gym.files.atomic_files import write_text_atomic

from ..analysis.report import REPORT_FILES
from ..records import EPISODES
from .suite_toml import dumps_suites, load_suites
from .suites import Suite

RUN_INFO = "run.json"
#: The lock of a folder being written (``run_lock``); not a run's file: never replaced.
LOCK_FILE = "bench.lock"
SUITES_FILE = "suites.toml"
TOOL = "pkm-gym bench"
#: Everything a run writes, so that replacing one leaves nothing of it behind.
RUN_FILES = (EPISODES, RUN_INFO, SUITES_FILE, *REPORT_FILES)


@contextmanager
def run_lock(folder: Path, name: str = LOCK_FILE, tool: str = TOOL) -> Iterator[None]:
    """Hold ``folder``'s lock for the block, so that one session at a time writes a run
    folder: ``LOCK_FILE``, an exclusive ``flock`` on a file that names the holder (pid,
    host, start). ValueError naming the holder when a live session holds it. A lock file
    whose session ended without removing it (killed) is taken over, saying so on
    stderr; one left by a host other than this one is refused, being unknowable from
    here. The folder is created if need be (and removed again if the block leaves it
    empty). ``name`` and ``tool``: the lock file's name and the command that holds it
    (``pkm-gym train`` holds its folder too)."""
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{folder} is a file; give a folder for the results")
    created = not folder.exists()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(f"cannot create {folder}: {error.strerror}") from None
    path = folder / name
    descriptor = _lock(path, tool)
    try:
        yield
    finally:
        path.unlink(missing_ok=True)
        os.close(descriptor)
        if created and not any(folder.iterdir()):
            folder.rmdir()


def _lock(path: Path, tool: str) -> int:
    """A descriptor of ``path`` holding its exclusive flock, the holder's line written."""
    import fcntl

    while True:
        descriptor = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(_read(descriptor)) or "a session that is starting"
            os.close(descriptor)
            raise ValueError(
                f"{path.parent} is being written by another {tool} ({holder}); "
                "wait for it to end, or give another folder"
            ) from None
        try:
            if os.path.samestat(os.fstat(descriptor), os.stat(path)):
                break  # else its holder removed it between the open and the lock
        except FileNotFoundError:
            pass
        os.close(descriptor)
    previous = _read(descriptor)
    if previous:
        left = _holder(previous)
        if previous.get("host") != socket.gethostname():
            os.close(descriptor)
            raise ValueError(
                f"{path} names a {tool} on another host ({left}); if it is not "
                f"running, remove {path}"
            )
        print(f"{path}: taking over the lock of {left}, no longer running", file=sys.stderr)
    mine = {"pid": os.getpid(), "host": socket.gethostname(), "started": now()}
    os.ftruncate(descriptor, 0)
    os.pwrite(descriptor, (json.dumps(mine) + "\n").encode(), 0)
    os.fsync(descriptor)
    return descriptor


def _read(descriptor: int) -> dict[str, Any]:
    """The holder's line in an open lock file (empty: none yet, or not readable)."""
    try:
        holder = json.loads(os.pread(descriptor, 4096, 0) or b"{}")
    except ValueError:
        return {}
    return holder if isinstance(holder, dict) else {}


def _holder(holder: dict[str, Any]) -> str:
    """``holder`` as ``pid 12 on host since 2026-01-02 03:04:05``; "" when unknown."""
    if not holder:
        return ""
    return f"pid {holder.get('pid')} on {holder.get('host')} since {holder.get('started')}"


def holds_run(folder: Path) -> bool:
    """Whether ``folder`` holds a run of ``pkm-gym bench`` (its run.json says so)."""
    try:
        return json.loads((folder / RUN_INFO).read_text()).get("tool") == TOOL
    except (OSError, ValueError, AttributeError):
        return False


def prepare_folder(folder: Path, resume: bool = False, force: bool = False) -> None:
    """Make the folder (created and locked by ``run_lock``) ready for a run, or
    ValueError with nothing written: a non-empty folder that holds no run, a run
    without ``resume`` or ``force``, or ``resume`` where there is no run. ``force``
    deletes the previous run's files."""
    if resume:
        run_suites(folder)  # a run, with its suites
        return
    if any(path.name != LOCK_FILE for path in folder.iterdir()):
        if not holds_run(folder):
            raise ValueError(
                f"{folder} is not empty and holds no pkm-gym bench run; give a new or empty folder"
            )
        if not force:
            raise ValueError(
                f"{folder} holds a previous run: --resume {folder} to finish it, "
                "or --force to replace it"
            )
        for name in RUN_FILES:
            (folder / name).unlink(missing_ok=True)
        for partial in folder.glob(".*.partial*"):
            partial.unlink()


def run_suites(folder: Path) -> list[Suite]:
    """The suites of the run in ``folder``; ValueError if it holds none."""
    if not holds_run(folder):
        raise ValueError(f"{folder} holds no pkm-gym bench run to resume")
    return load_suites(folder / SUITES_FILE)


def write_suites(folder: Path, suites: list[Suite]) -> None:
    """``suites`` into the folder's suites.toml, with the suites of a previous run there
    that ``suites`` does not name (their records stay in the folder)."""
    names = {suite.name for suite in suites}
    kept = run_suites(folder) if (folder / SUITES_FILE).exists() else []
    merged = [*suites, *(suite for suite in kept if suite.name not in names)]
    header = "# The suites of this run: pkm-gym bench --resume FOLDER, or --suite THIS_FILE\n\n"
    _write(folder / SUITES_FILE, header + dumps_suites(merged))


def write_run_info(folder: Path, session: dict[str, Any]) -> None:
    """run.json: this tool's mark and one entry per session (run or resume), the
    latest ``session`` replacing an entry with the same start time. Each entry's
    ``status`` says how its session ended ("complete", "stopped by SIGINT", "failed:
    ..."); an earlier entry without one, whose session was killed before it could say
    (the folder's lock is held by this one), is marked "killed"."""
    try:
        sessions = json.loads((folder / RUN_INFO).read_text())["sessions"]
    except (OSError, ValueError, KeyError, TypeError):
        sessions = []
    earlier = [
        s
        for s in (sessions if isinstance(sessions, list) else [])
        if isinstance(s, dict) and s.get("started") != session["started"]
    ]
    sessions = [s if "status" in s else s | {"status": "killed"} for s in earlier] + [session]
    _write(folder / RUN_INFO, json.dumps({"tool": TOOL, "sessions": sessions}, indent=2) + "\n")


def now() -> str:
    return time.strftime("%Y-%m-%d %H:%M:%S")


def _write(path: Path, text: str) -> None:
    try:
        write_text_atomic(path, text)
    except OSError as error:
        raise ValueError(f"cannot write {path}: {error.strerror}") from None
