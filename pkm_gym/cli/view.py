"""``pkm-gym view``: the options of the episode viewer in the browser; its work is
``pkm_gym.viewer.command``'s."""

from __future__ import annotations

import argparse
from pathlib import Path

from pkm_gym.cli.arguments import (
    add_force_argument,
    add_trust_argument,
    env_kwargs_text,
    output_file,
    output_folder,
)


def add_parser(commands: argparse._SubParsersAction) -> None:
    """The ``view`` command and its options."""
    view = commands.add_parser(
        "view",
        help="watch and drive an episode in the browser (the view extra), or step through "
        "a logged one",
    )
    view.add_argument("--env", default="pkm_gym/Puma560EyeToHand-v0", help="env id")
    view.add_argument("--env-kwargs", type=env_kwargs_text, default="", help="env kwargs as JSON")
    view.add_argument("--controller", default="pkm", help="controller spec (see bench)")
    view.add_argument("--seed", type=int, default=0, help="task seed")
    view.add_argument(
        "--replay",
        type=Path,
        default=None,
        metavar="FILE",
        help="an episodes.jsonl: step through its logged episodes instead",
    )
    view.add_argument("--host", default="127.0.0.1", help="address to serve on")
    view.add_argument("--port", type=int, default=8080, help="port to serve on")
    view.add_argument(
        "--out",
        type=output_folder,
        default=Path("pkm-gym-view"),
        help="the folder Save writes episodes.jsonl into",
    )
    view.add_argument(
        "--rerun",
        type=output_file,
        default=None,
        metavar="FILE.rrd",
        help="also log every state shown to a Rerun recording (the rerun extra)",
    )
    add_force_argument(view)
    add_trust_argument(view)
    view.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Serve the viewer until Ctrl-C (``viewer.command.run_view``); 0 once stopped."""
    from pkm_gym.viewer.command import run_view

    return run_view(args)
