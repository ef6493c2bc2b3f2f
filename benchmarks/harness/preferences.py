"""Preferences: defaults for ``pkm-gym bench`` from the ``[bench]`` table of a TOML
file, ``pkm-gym.toml`` in the working directory or one given with ``--config``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .suite_toml import check_keys, read_toml

CONFIG_FILE = "pkm-gym.toml"
BENCH_KEYS = ("workers", "out", "backend", "address")


@dataclass(frozen=True)
class Preferences:
    """Worker processes, output folder, backend ("local" or "ray") and Ray address;
    None where the file gives none."""

    workers: int | None = None
    out: Path | None = None
    backend: str | None = None
    address: str | None = None


def _typed(table: dict[str, Any], key: str, kind: type, where: str) -> Any:
    value = table.get(key)
    if value is not None and (not isinstance(value, kind) or isinstance(value, bool)):
        raise ValueError(f"{where}: {key} must be {'an integer' if kind is int else 'text'}")
    return value


def load_preferences(path: Path | None = None, cwd: Path | None = None) -> Preferences:
    """The preferences in ``path``, or in ``pkm-gym.toml`` in ``cwd`` (default: the
    working directory) when there is one; none otherwise. A relative ``out`` is taken
    from the file's folder."""
    if path is None:
        path = (cwd or Path.cwd()) / CONFIG_FILE
        if not path.is_file():
            return Preferences()
    tables = read_toml(path)
    check_keys(tables, ("bench",), str(path))
    table = tables.get("bench", {})
    where = f"{path} [bench]"
    if not isinstance(table, dict):
        raise ValueError(f"{where}: expected a table")
    check_keys(table, BENCH_KEYS, where)
    workers = _typed(table, "workers", int, where)
    if workers is not None and workers < 1:
        raise ValueError(f"{where}: workers must be at least 1")
    out = _typed(table, "out", str, where)
    return Preferences(
        workers,
        path.parent / Path(out).expanduser() if out is not None else None,
        _typed(table, "backend", str, where),
        _typed(table, "address", str, where),
    )
