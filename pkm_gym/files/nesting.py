"""Deeply nested input refused in one wording. The JSON and TOML parsers recurse once per
level of arrays and objects, so that a small text nested thousands deep ends in a
RecursionError; the readers of env kwargs, suite files, policy files and records turn
that, and anything nested deeper than ``MAX_NESTING`` levels, into one ValueError."""

from __future__ import annotations

import json
from typing import Any

#: Levels of arrays and objects (tables) a value read from JSON or TOML may hold; what
#: pkm-gym reads holds at most five.
MAX_NESTING = 64


def nesting_error(source: str) -> ValueError:
    """The one error of deep nesting in ``source`` (a file, an option)."""
    return ValueError(f"{source} is nested deeper than {MAX_NESTING} levels")


def check_nesting(value: Any, source: str) -> None:
    """``nesting_error`` unless ``value`` (parsed JSON or TOML) holds at most
    ``MAX_NESTING`` levels of lists and dicts; walks without recursion."""
    stack = [(value, 1)] if isinstance(value, dict | list) else []
    while stack:
        item, depth = stack.pop()
        if depth > MAX_NESTING:
            raise nesting_error(source)
        children = item.values() if isinstance(item, dict) else item
        stack.extend((child, depth + 1) for child in children if isinstance(child, dict | list))


def loads_json(text: str | bytes, source: str) -> Any:
    """``json.loads(text)``, with nesting deeper than ``MAX_NESTING`` (or deep enough to
    exhaust the parser's recursion) as ``nesting_error``; JSONDecodeError as json gives."""
    try:
        value = json.loads(text)
    except RecursionError:
        raise nesting_error(source) from None
    check_nesting(value, source)
    return value
