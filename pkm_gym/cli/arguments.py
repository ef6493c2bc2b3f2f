"""The ``pkm-gym`` parser's parts that several commands share: the argparse subclass
with one-line errors and defaults in its help, the argument types that check a value as
it is parsed, and the options that several commands take alike."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import NoReturn

import numpy as np

#: The help of a video's ``--fps``: the rate without it, and that a rate given wins. The
#: numbers are ``pkm_gym.files.video``'s and the envs' render_fps (a test checks they agree);
#: importing them here would load OpenCV and MuJoCo for every command.
FPS_HELP = (
    "frames per second, kept as given; without it, the env's 20, except that an episode "
    "too short to fill 2.5 s at 20 fps is slowed to fill it (4 fps at the slowest); the "
    "first frame is held 0.5 s and the last at least 1 s, so that the video lasts at "
    "least 4 s"
)


def one_line(text: str) -> str:
    """``text`` with its runs of whitespace (newlines too) as single spaces."""
    return " ".join(text.split())


def _shown_default(value: object) -> str | None:
    """``value`` as ``--help`` shows it after ``default:``, or None to show nothing (no
    value, or a flag that is off)."""
    if value is None or value is False or value == "" or value is argparse.SUPPRESS:
        return None
    if isinstance(value, tuple | list):
        return " ".join(str(item) for item in value)
    return str(value)


class _HelpFormatter(argparse.HelpFormatter):
    """argparse's help with each option's default (where it has one and its help does not
    already say it) and no reST markup."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = (action.help or "").replace("``", "")
        shown = _shown_default(action.default)
        if action.option_strings and shown is not None and "default" not in text:
            text += f" (default: {shown.replace('%', '%%')})"
        return text


class Parser(argparse.ArgumentParser):
    """argparse whose error is one line, ``pkm-gym bench: error: ...``, followed by the
    usage of the command that failed to parse (status 2)."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def error(self, message: str) -> NoReturn:
        """argparse's error: ``message`` on one line (``usage_error``)."""
        self.usage_error(one_line(message))

    def usage_error(self, message: str) -> NoReturn:
        """Exit with status 2: ``message`` as this command's error line, then its usage."""
        self.exit(2, f"{self.prog}: error: {message}\n{self.format_usage()}")


def at_least_one(text: str) -> int:
    """``text`` as an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _number(text: str, low: float, above: bool) -> float:
    """``text`` as a finite number above ``low`` (``above``) or at least ``low``."""
    bound = f"> {low:g}" if above else f">= {low:g}"
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number {bound}, got {text!r}") from None
    if not math.isfinite(value) or value < low or (above and value == low):
        raise argparse.ArgumentTypeError(f"must be a finite number {bound}, got {text!r}")
    return value


def positive(text: str) -> float:
    """``text`` as a finite number > 0."""
    return _number(text, 0.0, above=True)


def non_negative(text: str) -> float:
    """``text`` as a finite number >= 0."""
    return _number(text, 0.0, above=False)


def seed_text(text: str) -> str:
    """``text`` as given, once it parses as seeds (``suites.parse_seeds``)."""
    from pkm_gym.benchmarks.harness.suites import parse_seeds

    try:
        parse_seeds(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return text


def env_kwargs_text(text: str) -> str:
    """``text`` as given, once it parses as a JSON object."""
    from pkm_gym.files.nesting import loads_json

    try:
        kwargs = loads_json(text, "the JSON") if text else {}
    except json.JSONDecodeError as error:
        raise argparse.ArgumentTypeError(f"not valid JSON: {error}") from None
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    if not isinstance(kwargs, dict):
        raise argparse.ArgumentTypeError(f"must be a JSON object, got {text!r}")
    return text


def json_object(text: str) -> dict:
    """``text`` parsed, once it is a JSON object."""
    from pkm_gym.files.nesting import loads_json

    return loads_json(env_kwargs_text(text), "the JSON") if text else {}


def _no_file_above(path: Path) -> Path:
    """``path``, once no file stands where one of its folders would be."""
    for folder in path.parents:
        if folder.exists():
            if not folder.is_dir():
                raise argparse.ArgumentTypeError(f"{folder} is a file, not a folder")
            break
    return path


def output_folder(text: str) -> Path:
    """A folder to write into, which need not exist; no file in the way."""
    path = Path(text).expanduser()
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a file, not a folder")
    return _no_file_above(path)


def output_file(text: str) -> Path:
    """A file to write, whose folders need not exist; no folder or file in the way."""
    path = Path(text).expanduser()
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a folder, not a file")
    return _no_file_above(path)


def parse_q(text: str) -> np.ndarray:
    """``--q``: comma-separated joint angles in degrees, as radians."""
    try:
        return np.radians([float(v) for v in text.split(",")])
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--q wants comma-separated joint angles in degrees, got {text!r}"
        ) from None


def add_env_arguments(
    parser: argparse.ArgumentParser, seeds: bool, required: bool | None = None
) -> None:
    """--env (required unless ``seeds`` or ``required`` says not), --env-kwargs and,
    with ``seeds``, --seeds."""
    parser.add_argument(
        "--env",
        required=not seeds if required is None else required,
        help="env id, e.g. pkm_gym/Puma560EyeToHand-v0",
    )
    parser.add_argument(
        "--env-kwargs",
        type=env_kwargs_text,
        default="",
        help="env kwargs as JSON, e.g. '{\"n_joints\": 3}'",
    )
    if seeds:
        parser.add_argument("--seeds", type=seed_text, help="seeds: 0-99, or 1,5,9 (default 0-9)")


def add_force_argument(parser: argparse.ArgumentParser) -> None:
    """--force: write over an existing output."""
    parser.add_argument(
        "--force",
        action="store_true",
        help="write over an existing output (a file, or a folder that holds files)",
    )


def add_trust_argument(parser: argparse.ArgumentParser) -> None:
    """--trust-model: allow stable-baselines3's pickle files."""
    parser.add_argument(
        "--trust-model",
        action="store_true",
        help="allow stable-baselines3 pickle files (.zip, .pkl), which run any code they "
        "hold: only for models from a trusted source",
    )
