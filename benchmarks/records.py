"""Episode records on disk: ``episodes.jsonl``, one JSON record a line, appended as each
episode finishes and flushed at once, so a run that is killed keeps every episode it
finished. A record's key is (suite name, controller spec, seed)."""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from types import TracebackType
from typing import Any

from pkm_gym.atomic_files import write_text_atomic

EPISODES = "episodes.jsonl"
#: Fields that measure the machine, not the episode: they differ between runs.
TIMING_FIELDS = (
    "wall_ms_per_step",
    "act_ms_per_step",
    "env_ms_per_step",
    "privileged_ms_per_step",
)

Key = tuple[str, str, int]


def record_key(record: dict[str, Any]) -> Key:
    """(suite name, controller spec, seed) of a record."""
    return record["suite"], record["controller"], record["seed"]


def read_records(path: Path) -> list[dict[str, Any]]:
    """The records of an ``episodes.jsonl`` (none if it does not exist). A last line
    without its newline, a write cut short by a kill, is dropped with one line on
    stderr saying so; any other line that is not a JSON object is an error."""
    if not path.exists():
        return []
    lines = path.read_bytes().split(b"\n")
    torn = lines.pop()
    records = []
    for number, line in enumerate(lines, 1):
        try:
            record = json.loads(line)
        except ValueError:
            record = None
        if not isinstance(record, dict):
            raise ValueError(f"{path}, line {number}: not a JSON record")
        records.append(record)
    if torn:
        print(f"{path}: dropped a torn last line (a write cut short)", file=sys.stderr)
    return records


def ordered(records: list[dict[str, Any]], keys: list[Key]) -> list[dict[str, Any]]:
    """``records`` in the order of ``keys``; records of other keys follow, as they were."""
    rank = {key: index for index, key in enumerate(keys)}
    return sorted(records, key=lambda record: rank.get(record_key(record), len(rank)))


def write_records(path: Path, records: Iterable[dict[str, Any]]) -> None:
    """Replace ``path`` with ``records`` (whole or not at all)."""
    write_text_atomic(path, "".join(json.dumps(record) + "\n" for record in records))


class RecordWriter:
    """Appends records to ``path``: one line each, flushed at once and synced to disk
    at most every ``sync_s`` seconds and on close. A torn last line is cut first."""

    def __init__(self, path: Path, sync_s: float = 1.0) -> None:
        if path.exists():
            data = path.read_bytes()
            end = data.rfind(b"\n") + 1
            if end < len(data):
                os.truncate(path, end)
        self.file = open(path, "a", encoding="utf-8")  # noqa: SIM115  (closed in close())
        self.sync_s = sync_s
        self.synced = time.monotonic()

    def append(self, record: dict[str, Any]) -> None:
        self.file.write(json.dumps(record) + "\n")
        self.file.flush()
        if time.monotonic() - self.synced >= self.sync_s:
            self.sync()

    def sync(self) -> None:
        os.fsync(self.file.fileno())
        self.synced = time.monotonic()

    def close(self) -> None:
        try:
            self.sync()
        finally:
            self.file.close()

    def __enter__(self) -> RecordWriter:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()
