"""The folder of a benchmark run: ``episodes.jsonl``, the run's suites
(``suites.toml``), ``run.json`` and the report. A non-empty folder is used only when it
holds a run of this tool: resumed, or replaced on request; everything is written
inside it."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from pkm_gym.benchmarks.records import EPISODES
from pkm_gym.benchmarks.report import REPORT_FILES
from pkm_gym.benchmarks.suite_toml import dumps_suites, load_suites
from pkm_gym.benchmarks.suites import Suite

from pkm_gym.atomic_files import write_text_atomic

RUN_INFO = "run.json"
SUITES_FILE = "suites.toml"
TOOL = "pkm-gym bench"
#: Everything a run writes, so that replacing one leaves nothing of it behind.
RUN_FILES = (EPISODES, RUN_INFO, SUITES_FILE, *REPORT_FILES)


def holds_run(folder: Path) -> bool:
    """Whether ``folder`` holds a run of ``pkm-gym bench`` (its run.json says so)."""
    try:
        return json.loads((folder / RUN_INFO).read_text()).get("tool") == TOOL
    except (OSError, ValueError, AttributeError):
        return False


def prepare_folder(folder: Path, resume: bool = False, force: bool = False) -> None:
    """Make ``folder`` ready for a run, or ValueError (nothing written): a file path, a
    non-empty folder that holds no run, a run without ``resume`` or ``force``, or
    ``resume`` where there is no run. ``force`` deletes the previous run's files."""
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{folder} is a file; give a folder for the results")
    if resume:
        run_suites(folder)  # a run, with its suites
        return
    if folder.is_dir() and any(folder.iterdir()):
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
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(f"cannot create {folder}: {error.strerror}") from None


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
    latest ``session`` replacing an entry with the same start time."""
    try:
        sessions = json.loads((folder / RUN_INFO).read_text())["sessions"]
    except (OSError, ValueError, KeyError):
        sessions = []
    sessions = [s for s in sessions if s.get("started") != session["started"]] + [session]
    _write(folder / RUN_INFO, json.dumps({"tool": TOOL, "sessions": sessions}, indent=2) + "\n")


def now() -> str:
    return time.strftime("%Y-%m-%d %H:%M:%S")


def _write(path: Path, text: str) -> None:
    try:
        write_text_atomic(path, text)
    except OSError as error:
        raise ValueError(f"cannot write {path}: {error.strerror}") from None
