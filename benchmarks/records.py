"""Episode records on disk: ``episodes.jsonl``, one JSON record a line, appended as each
episode finishes and flushed at once, so a run that is killed keeps every episode it
finished. A record's key is (suite name, controller spec, seed); read back, every record
is checked against one schema (``EpisodeRecord``) and each key counted once."""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from types import TracebackType
from typing import Annotated, Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from pkm_gym.files.atomic_files import write_text_atomic
from pkm_gym.files.nesting import loads_json

EPISODES = "episodes.jsonl"
#: Fields that measure the machine, not the episode: they differ between runs.
TIMING_FIELDS = (
    "wall_ms_per_step",
    "act_ms_per_step",
    "env_ms_per_step",
    "privileged_ms_per_step",
)

Key = tuple[str, str, int]
#: The most env steps a record may say it ran (numpy's int64, which the report counts in).
MAX_ITERATIONS = 2**63 - 1
NonNegative = Annotated[float, Field(ge=0)]


def final_px(record: dict[str, Any]) -> float | None:
    """The RMS error (px) at the episode's last step, None for a crashed worker's."""
    errors = record.get("errors_px")
    return float(errors[-1]) if errors else record.get("final_px")


def record_key(record: dict[str, Any]) -> Key:
    """(suite name, controller spec, seed) of a record."""
    return record["suite"], record["controller"], record["seed"]


class Tangents(BaseModel):
    """The Jacobian columns along the step direction kept for the first seed of a suite
    (``Episode``): ``estimated`` and ``exact`` (px/rad), one row per servo step, rows of
    the feature count, the two of one shape."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True, allow_inf_nan=False)

    estimated: Annotated[list[list[float]], Field(min_length=1)]
    exact: Annotated[list[list[float]], Field(min_length=1)]

    @model_validator(mode="after")
    def _one_shape(self) -> Tangents:
        widths = {len(row) for row in (*self.estimated, *self.exact)}
        if len(self.estimated) != len(self.exact) or len(widths) != 1 or 0 in widths:
            raise ValueError("estimated and exact must be rows of one length, as many of each")
        return self


class EpisodeRecord(BaseModel):
    """The fields of an episode record that the report, resume and replay read, with
    their types and units; a record's other fields are kept as they are. The key is
    (suite, controller, seed)."""

    # Floats finite (JSON's NaN and Infinity refused): the report's medians and plots
    # would carry them silently.
    model_config = ConfigDict(strict=True, extra="ignore", frozen=True, allow_inf_nan=False)

    env: str | None  # None: a camera's record (``pkm-gym servo --camera``)
    env_kwargs: dict[str, Any]
    suite: Annotated[str, Field(min_length=1)]
    controller: Annotated[str, Field(min_length=1)]
    seed: Annotated[int, Field(ge=0)]
    success: bool
    iterations: Annotated[int, Field(ge=0, le=MAX_ITERATIONS)]  # env steps
    final_px: float | None  # RMS pixel error at the end; None: the worker crashed
    failure: str | None
    errors_px: list[float]  # RMS pixel error after each step
    jacobian_cosines: list[float | None] | None
    joint_path_rad: float | None = None
    phases: list[str] = []
    events: list[list[Any]] = []
    steps: dict[str, Any] | None = None  # the step log (``step_log``)
    # Read by the report where present: final pose error (mm, deg), time per step (ms)
    # and the first episode's Jacobian columns (estimated and exact, px/rad).
    final_position_error_mm: NonNegative | None = None
    final_orientation_error_deg: NonNegative | None = None
    wall_ms_per_step: NonNegative | None = None
    act_ms_per_step: NonNegative | None = None
    env_ms_per_step: NonNegative | None = None
    privileged_ms_per_step: NonNegative | None = None
    tangents: Tangents | None = None  # absent when not kept: null is refused

    @field_validator("tangents", mode="before")
    @classmethod
    def _tangents_given(cls, value: Any) -> Any:
        if value is None:
            raise ValueError("null: leave the key out where no tangents were kept")
        return value


def check_record(record: Any, where: str) -> dict[str, Any]:
    """``record`` once it is a JSON object with ``EpisodeRecord``'s fields; ValueError
    in one line, ``where`` first, naming the first field that is missing or wrong."""
    if not isinstance(record, dict):
        raise ValueError(f"{where}: not a JSON record")
    try:
        EpisodeRecord.model_validate(record)
    except ValidationError as error:
        first = error.errors()[0]
        name = ".".join(map(str, first["loc"]))
        if first["type"] == "missing":
            raise ValueError(f"{where}: the record has no {name!r}") from None
        shown = repr(first["input"])
        shown = shown if len(shown) <= 60 else shown[:57] + "..."
        raise ValueError(f"{where}: {name}={shown}: {first['msg']}") from None
    return record


def read_records(path: Path) -> list[dict[str, Any]]:
    """The records of an ``episodes.jsonl`` (none if it does not exist), each checked
    against ``EpisodeRecord``; a line that is not a record is an error naming its
    number. A record whose key (suite, controller, seed) an earlier line holds is left
    out, counted once, with one line on stderr saying how many; so is a last line
    without its newline, a write cut short by a kill."""
    if not path.exists():
        return []
    lines = path.read_bytes().split(b"\n")
    torn = lines.pop()
    records: dict[Key, dict[str, Any]] = {}
    repeated: list[tuple[int, Key]] = []
    for number, line in enumerate(lines, 1):
        where = f"{path}, line {number}"
        try:
            record = check_record(loads_json(line, where), where)
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise ValueError(f"{where}: not a JSON record") from None
        key = record_key(record)
        if key in records:
            repeated.append((number, key))
        else:
            records[key] = record
    if repeated:
        number, (suite, controller, seed) = repeated[0]
        lines_repeat = "1 line repeats" if len(repeated) == 1 else f"{len(repeated)} lines repeat"
        print(
            f"{path}: {lines_repeat} an earlier record's suite, controller and seed (first: "
            f"line {number}, {suite} / {controller} / seed {seed}); each episode is counted once",
            file=sys.stderr,
        )
    if torn:
        print(f"{path}: dropped a torn last line (a write cut short)", file=sys.stderr)
    return list(records.values())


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
