"""Fuzz cases of ``episodes.jsonl`` (``pkm_gym.benchmarks.checks.fuzz.files``): lines of real
records with step logs, records with an outcome field doctored, a field missing or junk,
a step log broken or a zlib bomb, repeats, a torn last line and lines that are no
record; read by ``pkm-gym report``, planned as ``bench --resume`` plans, and replayed by
``pkm-gym replay``."""

from __future__ import annotations

import contextlib
import io
import json
import tempfile
import zlib
from base64 import b64encode
from functools import cache
from pathlib import Path
from typing import Any

from hypothesis import strategies as st

from .classes import (
    ACCEPTED,
    DEEP,
    ENV_ID,
    CaseTimeout,
    bounded,
    judge_error,
    unclear,
)
from .cli import judge_usage, run_cli

BASE_KWARGS = {"n_joints": 3, "start_within_rad": 0.3}
BASE_SUITE = "fuzz base"
BASE_CONTROLLERS = ("pkm", "broyden")
BASE_SEEDS = (0, 1, 2)


@cache
def base_records() -> tuple[str, ...]:
    """JSON lines of real records (``BASE_SUITE``, each controller and seed), with their
    step logs; made once."""
    from ...harness.jobs import JobRunner

    suite = base_suite()
    runner = JobRunner([suite])
    try:
        lines = [
            json.dumps(runner((suite.name, spec, seed)))
            for spec in BASE_CONTROLLERS
            for seed in BASE_SEEDS
        ]
    finally:
        runner.close()
    return tuple(lines)


def base_suite():
    """The suite of the base records."""
    from ...harness.suites import Suite

    return Suite(
        ENV_ID, dict(BASE_KWARGS), BASE_SEEDS, name=BASE_SUITE, controllers=BASE_CONTROLLERS
    )


# ----- episodes.jsonl ------------------------------------------------------------------
JUNK_VALUES = st.sampled_from(
    [
        None,
        "x",
        "",
        -1,
        -0.5,
        0,
        1.5,
        True,
        [],
        {},
        [1, "a"],
        10**30,
        [10**30],
        float("nan"),
        float("inf"),
        [float("nan")],
        [[1.0], [1.0, 2.0]],
        {"a": 1},
        {"estimated": [], "exact": []},
        {"estimated": [[1.0]], "exact": [[1.0, float("inf")]]},
    ]
)
FIELDS = (
    "env",
    "env_kwargs",
    "suite",
    "controller",
    "seed",
    "success",
    "iterations",
    "final_px",
    "failure",
    "errors_px",
    "jacobian_cosines",
    "joint_path_rad",
    "phases",
    "events",
    "steps",
    "final_position_error_mm",
    "final_orientation_error_deg",
    "wall_ms_per_step",
    "env_ms_per_step",
    "tangents",
)
RAW_LINES = st.sampled_from(
    [
        "",
        "{",
        "[]",
        '{"a": 1}',
        "null",
        "5",
        '"record"',
        "[" * DEEP + "]" * DEEP,
        '{"steps": ' + "[" * DEEP + "]" * DEEP + "}",
        "\x00\xff garbage",
        "NaN",
    ]
)


@cache
def _bomb() -> str:
    """Base64 of zlib-compressed zeros that inflate to 200 MB from about 200 kB."""
    return b64encode(zlib.compress(bytes(200_000_000), 9)).decode()


def _zlib_bomb(record: dict[str, Any]) -> dict[str, Any]:
    """``record`` with its first packed step array swapped for ``_bomb`` (far past its
    declared size)."""
    steps = record.get("steps")
    if not isinstance(steps, dict):
        return record
    for key, packed in steps.items():
        if isinstance(packed, dict) and "zlib_b64" in packed:
            return record | {"steps": steps | {key: packed | {"zlib_b64": _bomb()}}}
    return record


def _shuffled_steps(record: dict[str, Any], draw) -> dict[str, Any]:
    """``record`` with one entry of its step log (or of a packed array) set to junk."""
    steps = record.get("steps")
    if not isinstance(steps, dict) or not steps:
        return record
    key = draw(st.sampled_from(sorted(steps)))
    value = steps[key]
    if isinstance(value, dict) and value and draw(st.booleans()):
        inner = draw(st.sampled_from(sorted(value)))
        junk = draw(st.one_of(JUNK_VALUES, st.sampled_from(["!!", "AAAA", [-1], [10**9, 10**9]])))
        return record | {"steps": steps | {key: value | {inner: junk}}}
    return record | {"steps": steps | {key: draw(JUNK_VALUES)}}


@st.composite
def record_line(draw) -> tuple[str, str]:
    """One line of an episodes.jsonl and what it is: "base" (a real record as it was),
    "doctored" (a real record with an outcome field changed, its step log kept), "mutated"
    (any other change) or "raw" (no record at all)."""
    lines = base_records()
    record = json.loads(draw(st.sampled_from(lines)))
    choice = draw(st.integers(0, 11))
    if choice <= 1:
        return json.dumps(record), "base"
    if choice == 2:
        name = draw(st.sampled_from(["success", "final_px", "iterations"]))
        doctored = {
            "success": not record["success"],
            "final_px": (record["final_px"] or 0.0) + 5.0,
            "iterations": record["iterations"] + 3,
        }[name]
        return json.dumps(record | {name: doctored}), "doctored"
    if choice <= 7:
        name = draw(st.sampled_from(FIELDS))
        if draw(st.integers(0, 3)) == 1:
            record.pop(name, None)
        else:
            record[name] = draw(JUNK_VALUES)
        return json.dumps(record), "mutated"
    if choice == 8:
        changed = _zlib_bomb(record) if draw(st.booleans()) else _shuffled_steps(record, draw)
        return json.dumps(changed), "mutated"
    if choice == 9:
        env = draw(st.sampled_from(["pkm_gym/Nope-v0", "CartPole-v1", "", "x" * 300]))
        kwargs = draw(st.sampled_from([{"n_joints": 5}, {"nope": 1}, {"n_joints": 3}]))
        return json.dumps(record | {"env": env, "env_kwargs": kwargs}), "mutated"
    if choice == 10:
        record["seed"] = draw(st.sampled_from([3, 7, 100, 2**40]))  # a seed outside the suite
        return json.dumps(record), "mutated"
    return draw(RAW_LINES), "raw"


@st.composite
def episodes_file(draw) -> tuple[bytes, list[tuple[str, str]]]:
    """The bytes of an episodes.jsonl of up to five lines (repeats among them), sometimes
    with a torn last line, and the lines with what each is."""
    lines = draw(st.lists(record_line(), min_size=0, max_size=5))
    if lines and draw(st.integers(0, 4)) == 0:
        lines.append(draw(st.sampled_from(lines)))
    text = "".join(line + "\n" for line, _ in lines)
    if lines and draw(st.integers(0, 6)) == 0:
        text = text[: -draw(st.integers(1, min(20, len(text))))]  # cut short by a kill
    return text.encode("utf-8", "surrogatepass"), lines


def _held_keys(data: bytes) -> set[tuple[Any, Any, Any]] | None:
    """The distinct (suite, controller, seed) of the file's complete lines, counted
    independently of ``records``; None when a complete line is no JSON object."""
    keys = set()
    for line in data.split(b"\n")[:-1]:
        try:
            record = json.loads(line)
        except ValueError:
            return None
        if not isinstance(record, dict):
            return None
        keys.add((record.get("suite"), record.get("controller"), record.get("seed")))
    return keys


def classify_report(data: bytes, lines: list[tuple[str, str]]) -> str:
    """``pkm-gym report`` on a folder holding the file; accepted: status 0, the count it
    prints equals the file's distinct records, and no NaN in summary.md."""
    kind, given = "report", [line[:120] for line, _ in lines]
    try:
        with bounded(), tempfile.TemporaryDirectory() as folder:
            (Path(folder) / "episodes.jsonl").write_bytes(data)
            outcome = run_cli(["report", folder])
            judged = judge_usage(kind, given, outcome)
            if judged is not None:
                return judged
            if outcome.status != 0:
                return unclear(kind, given, f"status {outcome.status}: {outcome.err[-300:]!r}")
            keys = _held_keys(data)
            if keys is None or f"{_count(len(keys))}; wrote the report" not in outcome.out:
                return unclear(kind, given, f"count differs from {keys}: {outcome.out[-200:]!r}")
            if "nan" in (Path(folder) / "summary.md").read_text().lower():
                return unclear(kind, given, "NaN in summary.md")
    except (Exception, CaseTimeout) as error:
        return unclear(kind, given, error)
    return ACCEPTED


def _count(number: int) -> str:
    return f"{number} episode" + ("" if number == 1 else "s")


def classify_resume(data: bytes, lines: list[tuple[str, str]]) -> str:
    """A run folder (``BASE_SUITE``'s suites.toml and run.json) with the file, planned
    as ``bench --resume`` plans it; accepted: the episodes left are the suite's jobs
    less the distinct records of them that the file holds."""
    from ...harness.harness import plan_jobs, plan_run
    from ...harness.run_folder import prepare_folder, run_suites, write_run_info
    from ...harness.suite_toml import dumps_suites

    kind, given = "resume", [line[:120] for line, _ in lines]
    try:
        with bounded(), tempfile.TemporaryDirectory() as name:
            folder = Path(name)
            (folder / "suites.toml").write_text(dumps_suites([base_suite()]))
            write_run_info(folder, {"started": "2026-01-01T00:00:00"})
            (folder / "episodes.jsonl").write_bytes(data)
            try:
                with contextlib.redirect_stderr(io.StringIO()):  # repeats and torn lines
                    prepare_folder(folder, resume=True)
                    suites = run_suites(folder)
                    plan = plan_run(suites, folder / "episodes.jsonl")
            except Exception as error:
                return judge_error(kind, given, error, [str(folder), "episodes", "suite"])
            keys = _held_keys(data)
            jobs = set(plan_jobs(suites))
            if keys is None or len(plan.todo) != len(jobs - keys):
                return unclear(kind, given, f"{len(plan.todo)} left of {len(jobs)}, keys {keys}")
    except (Exception, CaseTimeout) as error:
        return unclear(kind, given, error)
    return ACCEPTED


def classify_replay(data: bytes, lines: list[tuple[str, str]], allow_skip: bool) -> str:
    """``pkm-gym replay`` on the file; accepted: status 0 or 1 with its summary line,
    status 1 whenever a doctored record is among those replayed (its outcome fields
    contradict its log), and no NaN printed."""
    kind, given = "replay", [line[:120] for line, _ in lines]
    try:
        with bounded(), tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "episodes.jsonl"
            path.write_bytes(data)
            outcome = run_cli(["replay", str(path), *(["--allow-skip"] if allow_skip else [])])
            judged = judge_usage(kind, given, outcome)
            if judged is not None:
                return judged
            if outcome.status not in (0, 1) or "replayed" not in outcome.out:
                return unclear(kind, given, f"status {outcome.status}: {outcome.out[-300:]!r}")
            if "nan" in outcome.out.lower().replace("nano", ""):
                return unclear(kind, given, f"NaN in the output: {outcome.out[-300:]!r}")
            doctored = any(what == "doctored" for _, what in lines) and data.endswith(b"\n")
            if doctored and _first_of_doctored(lines) and outcome.status != 1:
                return unclear(kind, given, "a doctored record replayed with status 0")
    except (Exception, CaseTimeout) as error:
        return unclear(kind, given, error)
    return ACCEPTED


def _first_of_doctored(lines: list[tuple[str, str]]) -> bool:
    """Whether a doctored line is the first of its key (a later repeat is dropped)."""
    seen = set()
    for line, what in lines:
        try:
            record = json.loads(line)
            key = (record["suite"], record["controller"], record["seed"])
        except (ValueError, KeyError, TypeError):
            continue
        if key not in seen and what == "doctored":
            return True
        seen.add(key)
    return False
