"""Suites as TOML: a file of ``[[suite]]`` tables, each with a unique ``name``, an
``env`` id, ``env_kwargs``, ``seeds`` and controllers; read with errors that name the
file, the suite and the key, and written back (a run keeps its suites beside its
records)."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Any

from pkm_gym.files.nesting import check_nesting, nesting_error

from .suites import (
    Suite,
    check_env_id,
    format_seeds,
    parse_seeds,
    repeated_names,
    unique_seeds,
)

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

FILE_KEYS = ("controllers", "suite")
SUITE_KEYS = ("name", "env", "env_kwargs", "seeds", "controllers", "extra_controllers")
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def read_toml(path: Path) -> dict[str, Any]:
    """The tables of a TOML file; ValueError naming the file for a missing file or bad
    syntax."""
    try:
        with open(path, "rb") as file:
            return _checked(tomllib.load(file), str(path))
    except FileNotFoundError:
        raise ValueError(f"no such file: {path}") from None
    except RecursionError:
        raise nesting_error(str(path)) from None
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{path} is not valid TOML: {error}") from None


def _checked(tables: dict[str, Any], source: str) -> dict[str, Any]:
    """``tables``, once they hold at most ``MAX_NESTING`` levels."""
    check_nesting(tables, source)
    return tables


def check_keys(table: dict[str, Any], valid: tuple[str, ...], where: str) -> None:
    """ValueError naming the keys of ``table`` that are not in ``valid``."""
    unknown = [key for key in table if key not in valid]
    if unknown:
        raise ValueError(
            f"{where}: unknown key{'s' if len(unknown) > 1 else ''} "
            f"{', '.join(map(repr, unknown))}; valid: {', '.join(valid)}"
        )


def _spec(item: Any, where: str) -> str:
    """A controller spec from ``"pkm[law=gradient]"`` or ``{name = "pkm", law = "gradient"}``."""
    if isinstance(item, str) and item.strip():
        return item.strip()
    if isinstance(item, dict) and isinstance(item.get("name"), str):
        params = {key: value for key, value in item.items() if key != "name"}
        texts = {
            key: value if isinstance(value, str) else json.dumps(value)
            for key, value in params.items()
        }
        if any(re.search(r"[,\[\]=]", text) for text in texts.values()):
            raise ValueError(f"{where}: controller parameter values cannot hold , [ ] =")
        inner = ",".join(f"{key}={text}" for key, text in texts.items())
        return f"{item['name']}[{inner}]" if inner else item["name"]
    raise ValueError(f"{where}: a controller is a spec string or a table with a name")


def _specs(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, list):
        raise ValueError(f"{where}: expected a list of controllers")
    return tuple(_spec(item, where) for item in value)


def _seeds(value: Any, where: str) -> tuple[int, ...]:
    if isinstance(value, str):
        try:
            return parse_seeds(value)
        except ValueError as error:
            raise ValueError(f"{where}: {error}") from None
    if (
        isinstance(value, list)
        and value
        and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value)
    ):
        try:
            return unique_seeds(value, str(value))
        except ValueError as error:
            raise ValueError(f"{where}: {error}") from None
    raise ValueError(f'{where}: seeds are a range text like "0-99" or a list of integers')


def _suite(table: Any, common: tuple[str, ...], where: str) -> Suite:
    if not isinstance(table, dict):
        raise ValueError(f"{where}: expected a table")
    name = table.get("name")
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"{where}: every suite needs a name")
    where = f"{where} ({name!r})"
    check_keys(table, SUITE_KEYS, where)
    for key in ("env", "seeds"):
        if key not in table:
            raise ValueError(f"{where}: missing key {key!r}")
    try:
        check_env_id(table["env"])
    except ValueError as error:
        raise ValueError(f"{where}: {error}") from None
    kwargs = table.get("env_kwargs", {})
    if not isinstance(kwargs, dict):
        raise ValueError(f"{where}: env_kwargs must be a table")
    controllers = _specs(table["controllers"], where) if "controllers" in table else common
    extra = _specs(table.get("extra_controllers", []), where)
    if not controllers and not extra:
        raise ValueError(f"{where}: no controllers (give controllers here or at the top)")
    return Suite(
        table["env"],
        kwargs,
        _seeds(table["seeds"], where),
        extra,
        name=name.strip(),
        controllers=controllers,
    )


def loads_suites(text: str, source: str = "<string>") -> list[Suite]:
    """Suites from TOML text; ``source`` names it in errors. A top-level ``controllers``
    list is the default of every suite that gives none."""
    try:
        tables = _checked(tomllib.loads(text), source)
    except RecursionError:
        raise nesting_error(source) from None
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{source} is not valid TOML: {error}") from None
    return _suites_from(tables, source)


def load_suites(path: Path) -> list[Suite]:
    """Suites from a TOML file (see ``loads_suites``)."""
    return _suites_from(read_toml(path), str(path))


def _suites_from(tables: dict[str, Any], source: str) -> list[Suite]:
    check_keys(tables, FILE_KEYS, source)
    common = _specs(tables.get("controllers", []), f"{source}: controllers")
    entries = tables.get("suite")
    if not isinstance(entries, list) or not entries:
        raise ValueError(f"{source}: no suites (add [[suite]] tables)")
    suites = [_suite(entry, common, f"{source}: suite {i + 1}") for i, entry in enumerate(entries)]
    repeated = repeated_names(suites)
    if repeated:
        raise ValueError(f"{source}: suite names must be unique; repeated: {repeated}")
    return suites


def _value(value: Any) -> str:
    """``value`` as a TOML value (inline tables for dicts)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(item) for item in value) + "]"
    if isinstance(value, dict):
        items = ", ".join(f"{_key(key)} = {_value(item)}" for key, item in value.items())
        return "{ " + items + " }" if items else "{}"
    raise ValueError(f"TOML cannot hold {value!r}")


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else json.dumps(key, ensure_ascii=False)


def dumps_suites(suites: list[Suite]) -> str:
    """TOML text that ``loads_suites`` reads back to ``suites``."""
    blocks = []
    for suite in suites:
        lines = [
            "[[suite]]",
            f"name = {_value(suite.name)}",
            f"env = {_value(suite.env_id)}",
            f"env_kwargs = {_value(suite.env_kwargs)}",
            f"seeds = {_value(format_seeds(suite.seeds))}",
            f"controllers = {_value(suite.controllers)}",
            f"extra_controllers = {_value(suite.extra_controllers)}",
        ]
        blocks.append("\n".join(lines) + "\n")
    return "\n".join(blocks)
