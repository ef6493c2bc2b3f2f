"""Fuzz cases of the TOML files the CLI reads (``pkm_gym.benchmarks.checks.fuzz.files``): suite
files (``bench --suite FILE``), read as bench reads them before its first episode, and
preferences (``pkm-gym.toml``, ``bench --config FILE``)."""

from __future__ import annotations

import tempfile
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

TOML_VALUES = st.sampled_from(
    [
        "1",
        "0",
        "-1",
        "3",
        "1.5",
        "0.3",
        "inf",
        "nan",
        "-inf",
        "true",
        "false",
        '""',
        '"x"',
        '"eye_in_hand"',
        "[]",
        "[1, 2]",
        '[1, "a"]',
        "{}",
        "{ a = 1 }",
        "1e400",
        "9223372036854775807",
        "1979-05-27",
        "[" * DEEP + "]" * DEEP,
    ]
)
SEED_TEXTS = [
    '"0-2"',
    '"1,3"',
    '"5"',
    "[0, 1]",
    '"0-99999999999"',
    '"0-100000000"',
    '"5-1"',
    '"a"',
    '""',
    "-1",
    "[1.5]",
    "7",
    "[]",
    '"0-2,1"',
    '"-3-2"',
    "[-1, 2]",
]
ENV_TEXTS = [
    f'"{ENV_ID}"',
    '"pkm_gym/Js10EyeInHand-v0"',
    '"pkm_gym/Nope-v0"',
    '"CartPole-v1"',
    "5",
    '""',
]
CONTROLLER_TEXTS = [
    '["pkm"]',
    '["pkm", "broyden"]',
    '["ibvs-exact"]',
    '["pkm[law=gradient]"]',
    '["pkm[gain=x]"]',
    '["nope"]',
    '["sb3:nope"]',
    "[]",
    '"pkm"',
    "[1]",
    '["pkm", "pkm"]',
]


OPTION_VALUES = {
    "n_joints": ["3", "2", "6"],
    "start_within_rad": ["0.3", "inf", "1.0"],
    "camera": ['"eye_to_hand"', '"eye_in_hand"'],
    "max_step": ["0.05", "0.2"],
    "image_size": ["[320, 240]", "[640, 480]"],
    "pixel_noise": ["0.5", "0.0"],
}


def _rarely(draw, one_in: int) -> bool:
    """True one time in ``one_in`` (on a middle value: hypothesis favours the ends)."""
    return draw(st.integers(0, one_in - 1)) == one_in // 2


def _valid(draw, valid: Any, junk: st.SearchStrategy, one_in: int = 4) -> Any:
    """A draw of ``valid``, or of ``junk`` one time in ``one_in``."""
    return draw(junk) if _rarely(draw, one_in) else draw(valid)


@st.composite
def suite_table(draw, index: int) -> str:
    """One ``[[suite]]`` table: each key usually valid, else junk or left out."""
    lines = ["[[suite]]"]
    if not _rarely(draw, 10):
        names = st.sampled_from(['name = "s0"', 'name = ""', "name = 5"])
        lines.append(_valid(draw, st.just(f'name = "s{index}"'), names))
    if not _rarely(draw, 10):
        lines.append(
            f"env = {_valid(draw, st.sampled_from(ENV_TEXTS[:2]), st.sampled_from(ENV_TEXTS))}"
        )
    if draw(st.booleans()):
        options = draw(
            st.lists(st.sampled_from(sorted(OPTION_VALUES) + ["nope"]), max_size=3, unique=True)
        )
        pairs = ", ".join(
            f"{name} = {_valid(draw, st.sampled_from(OPTION_VALUES.get(name, ['1'])), TOML_VALUES)}"
            for name in options
        )
        lines.append(f"env_kwargs = {{ {pairs} }}" if not _rarely(draw, 10) else "env_kwargs = 3")
    if not _rarely(draw, 10):
        lines.append(
            f"seeds = {_valid(draw, st.sampled_from(SEED_TEXTS[:4]), st.sampled_from(SEED_TEXTS))}"
        )
    if draw(st.booleans()):
        valid = st.sampled_from(CONTROLLER_TEXTS[:4])
        lines.append(f"controllers = {_valid(draw, valid, st.sampled_from(CONTROLLER_TEXTS))}")
    if _rarely(draw, 10):
        lines.append(
            f"{draw(st.sampled_from(['seed', 'extra_controllers', 'envs']))} = {draw(TOML_VALUES)}"
        )
    return "\n".join(lines)


RAW_TOML = st.sampled_from(
    [
        "",
        "[[suite]",
        "suite = 5",
        "controllers = 5",
        "[suite]\nname = 'x'",
        "a = " + "[" * DEEP + "]" * DEEP,
        "\x00\x01\x02",
        "\ufeffcontrollers = ['pkm']",
        "x = { " * 300 + "}" * 300,
    ]
)


@st.composite
def suite_file(draw) -> str:
    """The text of a suite file: top-level controllers, one to three suite tables, or
    something that is no suite file."""
    if _rarely(draw, 8):
        return draw(RAW_TOML)
    head = (
        f"controllers = {draw(st.sampled_from(CONTROLLER_TEXTS))}\n\n"
        if draw(st.booleans())
        else ""
    )
    tables = [draw(suite_table(index)) for index in range(draw(st.integers(1, 3)))]
    return head + "\n\n".join(tables) + "\n"


def classify_suite_file(text: str) -> str:
    """The suite file as ``bench --suite FILE`` reads it before its first episode: the
    suites loaded, their controllers built on their envs, a run planned; accepted when
    that succeeds and the suites written back (``suites.toml``, what resume reads) read
    back equal."""
    from ...harness.harness import check_controllers, plan_run
    from ...harness.suite_toml import dumps_suites, loads_suites
    from ...harness.suites import get_suite

    kind = "suite TOML"
    try:
        with bounded(), tempfile.TemporaryDirectory() as name:
            path = Path(name) / "suites.toml"
            path.write_text(text, encoding="utf-8", errors="surrogatepass")
            try:
                suites = get_suite(str(path))
                check_controllers(suites)
                plan_run(suites, Path(name) / "episodes.jsonl")
            except Exception as error:
                names = [str(path), *_words(text)]
                return judge_error(kind, text, error, names)
            if loads_suites(dumps_suites(suites)) != suites:
                return unclear(kind, text, "the suites written back read back different")
    except (Exception, CaseTimeout) as error:
        return unclear(kind, text, error)
    return ACCEPTED


def _words(text: str) -> list[str]:
    """The keys and quoted values of a TOML text, the names an error may give."""
    words = []
    for line in text.splitlines():
        key, _, value = line.partition("=")
        words.append(key.strip())
        words += [part for part in value.split('"')[1::2] if part]
    return [word for word in words if len(word) > 1]


PREFERENCE_VALUES = {
    "workers": st.sampled_from(["1", "4", "0", "-2", '"4"', "1.5", "true", "[]", "9" * 30]),
    "out": st.sampled_from(['"runs"', '"~/runs"', '""', "5", '"a/../b"', "[]", '"\\u0000"']),
    "backend": st.sampled_from(['"local"', '"ray"', '"nope"', "1", '""']),
    "address": st.sampled_from(['"auto"', '"127.0.0.1:6379"', "5", '""']),
    "worker": st.sampled_from(["1"]),
}


@st.composite
def preferences_file(draw) -> str:
    """The text of a pkm-gym.toml: a [bench] table of valid and junk keys, another
    table, a bench that is no table, or no TOML at all."""
    choice = draw(st.integers(0, 9))
    if choice == 0:
        return draw(RAW_TOML)
    if choice == 1:
        return draw(st.sampled_from(["bench = 5", "[other]\na = 1", "[bench.inner]\na = 1"]))
    names = draw(st.lists(st.sampled_from(sorted(PREFERENCE_VALUES)), max_size=4, unique=True))
    body = "\n".join(f"{name} = {draw(PREFERENCE_VALUES[name])}" for name in names)
    return f"[bench]\n{body}\n"


def classify_preferences(text: str) -> str:
    """``load_preferences`` of the file; accepted: each field None or of its type
    (workers at least 1, out a path beside the file)."""
    from ...harness.preferences import load_preferences

    kind = "preferences"
    try:
        with bounded(), tempfile.TemporaryDirectory() as name:
            path = Path(name) / "pkm-gym.toml"
            path.write_text(text, encoding="utf-8", errors="surrogatepass")
            try:
                found = load_preferences(path)
            except Exception as error:
                return judge_error(kind, text, error, [str(path)])
            typed = (
                found.workers is None or (type(found.workers) is int and found.workers >= 1)
            ) and all(
                value is None or type(value) is str for value in (found.backend, found.address)
            )
            if not typed or not (found.out is None or isinstance(found.out, Path)):
                return unclear(kind, text, f"loaded as {found}")
    except (Exception, CaseTimeout) as error:
        return unclear(kind, text, error)
    return ACCEPTED
