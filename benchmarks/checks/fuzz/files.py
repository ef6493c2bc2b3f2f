"""Fuzz cases of the files the CLI reads (``pkm_gym.benchmarks.checks.fuzz.runner``): suite TOML,
preferences, ``episodes.jsonl`` for ``report``, ``bench --resume`` and ``replay``, and
the image folders and goal images of ``pkm-gym servo``. Each case writes its files to a
fresh temporary folder and runs what the CLI runs on them: ``pkm-gym report``,
``replay`` and ``servo`` through ``cli.main`` in this process (with ``--debug``, so that
an error reaches the case as the exception it is), a suite file and a resumed folder
through the functions ``bench`` calls before its first episode (``get_suite``,
``check_controllers``, ``prepare_folder``, ``plan_run``), preferences through
``load_preferences``. A case is refused clearly for a usage error (status 2) or a
ValueError or OSError on one line naming the file or what it holds, accepted sanely
when the command's outcome is the expected one (counts as the distinct records, no NaN,
status 1 where a doctored record's outcome is contradicted by its step log), and
unclear otherwise (``fuzz_classes``)."""

from __future__ import annotations

from collections.abc import Callable

from hypothesis import strategies as st

from .images import classify_servo, servo_case
from .records import (
    classify_replay,
    classify_report,
    classify_resume,
    episodes_file,
)
from .toml import (
    classify_preferences,
    classify_suite_file,
    preferences_file,
    suite_file,
)

#: Each kind of CLI file case: its strategy and its classifier.
FILE_KINDS: dict[str, tuple[st.SearchStrategy, Callable[..., str]]] = {
    "suite TOML": (suite_file(), classify_suite_file),
    "preferences": (preferences_file(), classify_preferences),
    "report episodes.jsonl": (episodes_file(), lambda drawn: classify_report(*drawn)),
    "resume episodes.jsonl": (episodes_file(), lambda drawn: classify_resume(*drawn)),
    "replay episodes.jsonl": (
        st.tuples(episodes_file(), st.booleans()),
        lambda drawn: classify_replay(*drawn[0], drawn[1]),
    ),
    "servo image folders": (servo_case(), classify_servo),
}
