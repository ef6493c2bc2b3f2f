"""The ``pkm-gym`` command line: the top parser, built from one module per command
(each with its options, ``add_parser``, and its work, ``run``), and the dispatch to the
command given. A command imports its heavy dependencies when it runs, not here."""

from __future__ import annotations

import argparse
import json

import pkm_gym
from pkm_gym.cli import (
    bench,
    dataset,
    demo,
    figures,
    goal_image,
    perf,
    render_model,
    replay,
    report,
    servo,
    train,
    video,
    view,
)
from pkm_gym.cli.arguments import Parser, one_line

DESCRIPTION = (
    "pkm-gym: environments, controllers and benchmarks of uncalibrated vision-based "
    "control of robot arms. Each command has its own --help."
)
#: The commands' modules, in the order ``pkm-gym --help`` lists them.
COMMANDS = (
    render_model,
    demo,
    bench,
    report,
    train,
    video,
    perf,
    figures,
    servo,
    goal_image,
    dataset,
    replay,
    view,
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``pkm-gym`` and its subcommands."""
    parser = Parser(prog="pkm-gym", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"pkm-gym {pkm_gym.__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(commands)
    for command in commands.choices.values():
        command.add_argument("--debug", action="store_true", help="show an error's traceback")
    return parser


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, Parser]:
    """The subcommands' parsers by name."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _check_env(args: argparse.Namespace) -> None:
    """Make the env that ``--env`` and ``--env-kwargs`` name once, so that an unknown or
    bad option is a usage error before anything runs."""
    if getattr(args, "env", None) is None:
        return
    import gymnasium as gym

    from pkm_gym.benchmarks.harness.suites import check_env_id

    check_env_id(args.env)
    try:
        gym.make(args.env, **json.loads(args.env_kwargs or "{}")).close()
    except (TypeError, ValueError) as error:  # the env's errors for unknown and bad options
        # gym.make re-raises the env's TypeError with all its kwargs appended; the env's
        # own error is its cause.
        wrapped = isinstance(error, TypeError) and isinstance(error.__cause__, TypeError)
        raise ValueError(f"--env-kwargs: {error.__cause__ if wrapped else error}") from error


def _named_extra(error: Exception) -> Exception:
    """A ModuleNotFoundError of an optional extra's module as the extra to install."""
    from pkm_gym.extras import EXTRAS, MissingExtraError, extra_of

    if isinstance(error, ModuleNotFoundError) and error.name and extra_of(error.name):
        name = extra_of(error.name)
        hint = EXTRAS[name][1]
        return MissingExtraError(f"{error.name} is missing: this needs the {name} extra: {hint}")
    return error


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``pkm-gym``: returns 0, or exits with one line on stderr, status 2
    for bad arguments or values and 1 when the run fails (``--debug`` shows the
    traceback instead)."""
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # argparse would name pkm-gym, not the subcommand, for these
        command = _subparsers(parser)[args.command]
        command.usage_error(f"unrecognized arguments: {' '.join(unknown)}")
    try:
        _check_env(args)
        return args.handler(args)
    except Exception as error:
        if args.debug:
            raise
        error = _named_extra(error)
        usage = isinstance(error, ValueError)
        plain = usage or isinstance(error, OSError | ImportError)
        message = str(error) if plain else repr(error)
        line = f"{parser.prog} {args.command}: error: {one_line(message)}"
        parser.exit(2 if usage else 1, line + "\n")
