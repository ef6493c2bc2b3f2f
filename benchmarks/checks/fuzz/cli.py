"""Running the CLI on a fuzz case's files (``pkm_gym.benchmarks.checks.fuzz.files``): ``cli.main``
in this process with ``--debug``, so that an error reaches the case as the exception it
is, and the judgement of what it did: a usage error (status 2) or a ValueError or
OSError on one line naming the file or what it holds is a clear refusal (``judge_error``),
anything else unclear. It drives the CLI, so it stands above it (tests/test_layers.py)."""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass
from typing import Any

from .classes import (
    REFUSED,
    judge_error,
    unclear,
)


@dataclass
class Outcome:
    """What a CLI command did: its status (None when it raised), what it printed, and
    the exception it raised (None when it returned)."""

    status: int | None
    out: str
    err: str
    error: BaseException | None = None


def run_cli(argv: list[str]) -> Outcome:
    """``cli.main(argv)`` in this process with ``--debug``, stdout and stderr captured."""
    from pkm_gym.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status: int | None = main([*argv, "--debug"])
        except SystemExit as stop:
            status = stop.code if isinstance(stop.code, int) else 1
        except Exception as error:
            return Outcome(None, out.getvalue(), err.getvalue(), error)
    return Outcome(status, out.getvalue(), err.getvalue())


#: What a CLI error about a file names: its path (a folder in it), an option, a record,
#: or, for servo, the frame or image it could not use.
CLI_NAMES = ["/", "--", "episodes", "record", "frame", "image", "goal", "camera"]


def judge_usage(kind: str, given: Any, outcome: Outcome) -> str | None:
    """Refused clearly for a usage error (status 2, its last line ``error: ...``),
    unclear for an exception that is no clear refusal; None when the command ran."""
    if outcome.error is not None:
        return judge_error(kind, given, outcome.error, CLI_NAMES)
    lines = outcome.err.strip().splitlines()
    if outcome.status == 2:
        if lines and ": error: " in lines[-1]:
            return REFUSED
        return unclear(kind, given, f"status 2 without an error line: {outcome.err[-300:]!r}")
    return None
