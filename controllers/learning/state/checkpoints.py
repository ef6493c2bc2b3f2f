"""Checkpoints of a training run, which are never read half-written and run no code when
read, whoever wrote them.

A run's checkpoint is the folder ``checkpoint/`` in its output folder:
``checkpoint.json`` (what was run, the trainer's state as JSON values, and the sha256 of
each array file it names) and the arrays, in ``state-STEPS.safetensors`` (safetensors:
a JSON header and raw tensors, no pickle). A new checkpoint writes its arrays under a
new name, then replaces ``checkpoint.json`` in one rename (the commit), then removes the
array files that ``checkpoint.json`` no longer names: a run killed at any moment leaves
the previous checkpoint whole. Reading checks every file against its sha256 (a file
changed, truncated or taken from another checkpoint is refused by name).

Also here: the generators every trainer restores (Python's, numpy's global, torch's
global) as JSON values and arrays, and ``StopSignals``, which turns
SIGINT and SIGTERM into a stop at the trainer's next checkpoint.
"""

from __future__ import annotations

import random
import signal
import sys
import threading
from dataclasses import dataclass, fields
from pathlib import Path
from types import FrameType
from typing import Any, TypeVar

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.numpy import load_file, save_file

from pkm_gym.files.atomic_files import atomic_path, write_text_atomic
from pkm_gym.files.nesting import loads_json

from ...models.policy_files import file_sha256

CHECKPOINT_DIR = "checkpoint"
MANIFEST = "checkpoint.json"
#: Version of the layout above; a checkpoint of another version is refused.
FORMAT = 1
#: Env steps between checkpoints without ``--checkpoint-every``: about 10 min of SAC at
#: 160 env steps/s (docs/learned.md), 10 s of 32-arm PPO at 9.4k/s (docs/training.md).
DEFAULT_EVERY = 100_000
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@dataclass(frozen=True)
class Checkpoint:
    """A checkpoint as read: its ``checkpoint.json`` record and its arrays by name."""

    record: dict[str, Any]
    arrays: dict[str, np.ndarray]


def checkpoint_folder(out_dir: Path) -> Path:
    """The checkpoint folder of the run in ``out_dir``."""
    return Path(out_dir) / CHECKPOINT_DIR


def has_checkpoint(out_dir: Path) -> bool:
    """Whether ``out_dir`` holds a checkpoint (its ``checkpoint.json``)."""
    return (checkpoint_folder(out_dir) / MANIFEST).is_file()


def write_checkpoint(
    out_dir: Path, record: dict[str, Any], arrays: dict[str, np.ndarray], steps: int
) -> Path:
    """Commit a checkpoint (module doc) of ``record`` (JSON values) and ``arrays`` taken
    after ``steps`` env steps; returns its ``checkpoint.json``."""
    folder = checkpoint_folder(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    name = f"state-{steps:012d}.safetensors"
    with atomic_path(folder / name) as temporary:
        save_file({key: np.array(value, order="C") for key, value in arrays.items()}, temporary)
    manifest = {"format": FORMAT, **record, "files": {name: file_sha256(folder / name)}}
    write_text_atomic(folder / MANIFEST, _dumps(manifest))
    for path in folder.iterdir():
        if path.name not in (MANIFEST, name) and not path.name.startswith("."):
            path.unlink()
    return folder / MANIFEST


def _dumps(record: dict[str, Any]) -> str:
    import json

    return json.dumps(record, indent=1, allow_nan=False) + "\n"


def read_record(out_dir: Path) -> dict[str, Any]:
    """The ``checkpoint.json`` record of the run in ``out_dir`` (its arrays unread);
    ValueError in one line when there is none or it is of another format."""
    path = checkpoint_folder(out_dir) / MANIFEST
    if not path.is_file():
        raise ValueError(f"{out_dir} holds no checkpoint ({CHECKPOINT_DIR}/{MANIFEST})")
    try:
        record = loads_json(path.read_text(), str(path))
    except (OSError, ValueError) as error:
        raise ValueError(f"cannot read {path}: {error}") from None
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise ValueError(f"{path} is not a checkpoint of format {FORMAT}")
    return record


def read_checkpoint(out_dir: Path) -> Checkpoint:
    """The checkpoint of the run in ``out_dir``; ValueError in one line when there is
    none, when it is of another format, or when its array file is missing or fails its
    sha256."""
    folder = checkpoint_folder(out_dir)
    path = folder / MANIFEST
    record = read_record(out_dir)
    files = record.get("files")
    if not isinstance(files, dict) or len(files) != 1:
        raise ValueError(f"{path} names no array file")
    ((name, digest),) = files.items()
    array_path = folder / str(name)
    if Path(str(name)).name != name or not array_path.is_file():
        raise ValueError(f"{path} names {name!r}, which is not in {folder}")
    if file_sha256(array_path) != digest:
        raise ValueError(f"{array_path} does not match the sha256 in {path}")
    try:
        arrays = load_file(array_path)
    except (OSError, SafetensorError) as error:
        raise ValueError(f"cannot read {array_path}: {error}") from None
    return Checkpoint(record, arrays)


# ----- generators ----------------------------------------------------------------------
Settings = TypeVar("Settings")


def settings_from_json(
    cls: type[Settings], values: dict[str, Any], what: str, tuples: tuple[str, ...] = ()
) -> Settings:
    """The settings dataclass ``cls`` from its JSON values in a checkpoint, the fields
    named in ``tuples`` (lists in JSON) as tuples; ValueError naming ``what`` for an
    unknown setting."""
    known = {item.name for item in fields(cls)}
    if not isinstance(values, dict) or values.keys() - known:
        raise ValueError(f"not {what} settings: {sorted(set(values) - known)}")
    return cls(**{**values, **{name: tuple(values[name]) for name in tuples if name in values}})


def global_rng_state() -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Python's, numpy's global and torch's global generator states, as JSON values and
    arrays (prefix ``rng/``)."""
    version, internal, gauss = random.getstate()
    name, keys, position, has_gauss, cached = np.random.get_state()
    record = {
        "python": [version, list(internal), gauss],
        "numpy": [name, int(position), int(has_gauss), float(cached)],
    }
    arrays = {"rng/numpy_keys": np.asarray(keys), "rng/torch": torch.get_rng_state().numpy()}
    return record, arrays


def set_global_rng_state(record: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """Put back what ``global_rng_state`` gave."""
    version, internal, gauss = record["python"]
    random.setstate((int(version), tuple(int(value) for value in internal), gauss))
    name, position, has_gauss, cached = record["numpy"]
    np.random.set_state((str(name), arrays["rng/numpy_keys"], position, has_gauss, cached))
    torch.set_rng_state(torch.from_numpy(arrays["rng/torch"].copy()))


# ----- stopping --------------------------------------------------------------------------
class StopSignals:
    """While entered (in the main thread), the first SIGINT or SIGTERM is kept in
    ``signum`` for the trainer to stop at its next checkpoint, saying so on stderr; a
    second one stops at once (KeyboardInterrupt; the previous checkpoint stays). The
    previous handlers come back on exit."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt(signal.Signals(signum).name)
        self.signum = signum
        name = signal.Signals(signum).name
        print(f"{name}: stopping at the next checkpoint ({name} again: now)", file=sys.stderr)

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            self._previous = {n: signal.signal(n, self._handle) for n in STOP_SIGNALS}
        return self

    def __exit__(self, *exc: object) -> None:
        for number, handler in self._previous.items():
            signal.signal(number, handler)
