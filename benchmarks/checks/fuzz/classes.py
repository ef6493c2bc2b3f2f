"""The classes of a fuzz case (``pkm_gym.benchmarks.checks.fuzz.runner``) and what decides them: a
case is refused clearly (an error of the expected kinds, on one line, naming the input),
accepted sanely (finite observations inside the space, a command's expected outcome) or
unclear (anything else: a traceback's error, a message of several lines or naming
nothing, NaN, or a hang past ``CASE_SECONDS``)."""

from __future__ import annotations

import signal
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

#: The env id of the env cases, and of the records and suites of the file cases.
ENV_ID = "pkm_gym/Puma560EyeToHand-v0"
REFUSED, ACCEPTED, UNCLEAR = "refused clearly", "accepted sanely", "unclear"
CLASSES = (REFUSED, ACCEPTED, UNCLEAR)
#: Wall time one case may take before it counts as a hang, s (the slowest accepted
#: cases, a CLI report with its plots, take about 2 s on a loaded 2-core machine).
CASE_SECONDS = 30.0
#: What made cases unclear, for the summary: (kind, what was given, what happened).
UNCLEAR_CASES: list[tuple[str, str, str]] = []


DEEP = 2000  # levels of nesting of the deeply nested cases (nesting.MAX_NESTING is 64)


class CaseTimeout(BaseException):
    """A case ran past its bound (a BaseException, so no ``except Exception`` of the
    code under test takes it for its own error)."""


@contextmanager
def bounded(seconds: float = CASE_SECONDS) -> Iterator[None]:
    """Raise ``CaseTimeout`` in the block once it has run ``seconds`` of wall time
    (SIGALRM: the main thread, on POSIX)."""

    def expire(signum: int, frame: Any) -> None:
        raise CaseTimeout(f"no answer within {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def unclear(kind: str, given: Any, happened: Any) -> str:
    """``UNCLEAR``, noting the case in ``UNCLEAR_CASES``."""
    shown = repr(given)
    UNCLEAR_CASES.append((kind, shown if len(shown) < 300 else shown[:297] + "...", repr(happened)))
    return UNCLEAR


def clear(error: BaseException, names: Iterable[str]) -> bool:
    """Whether ``error``'s message is one line naming one of ``names`` (any case)."""
    message = str(error)
    lowered = message.lower()
    return "\n" not in message and any(name.lower() in lowered for name in names)


def refusal(kind: str, given: Any, error: BaseException, names: Iterable[str]) -> str:
    """``REFUSED`` if ``error`` is clear about one of ``names``, else ``unclear``."""
    return REFUSED if clear(error, names) else unclear(kind, given, error)


def finite_in(space: Any, obs: dict[str, np.ndarray], rewards: Any = 0.0) -> bool:
    """Finite observations inside ``space`` and finite rewards."""
    finite = all(np.all(np.isfinite(value)) for value in obs.values())
    return finite and space.contains(obs) and bool(np.all(np.isfinite(rewards)))


def judge_error(kind: str, given: Any, error: BaseException, names: list[str]) -> str:
    """A ValueError or OSError clear about one of ``names``: refused clearly (what a
    file case's error must be: the CLI shows these as one line)."""
    if isinstance(error, ValueError | OSError) and clear(error, names):
        return REFUSED
    return unclear(kind, given, error)
