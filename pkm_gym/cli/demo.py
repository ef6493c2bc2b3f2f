"""``pkm-gym demo``: one PKM episode on the 6-joint PUMA 560, as a video and plots."""

from __future__ import annotations

import argparse
from pathlib import Path

from pkm_gym.cli.arguments import FPS_HELP, add_force_argument, output_folder, positive
from pkm_gym.cli.outputs import claim_output


def add_parser(commands: argparse._SubParsersAction) -> None:
    """The ``demo`` command and its options."""
    demo = commands.add_parser(
        "demo",
        help="one PKM episode on the 6-joint PUMA 560 (fixed camera): video and plots",
    )
    demo.add_argument(
        "--out", type=output_folder, default=Path("pkm-gym-demo"), help="output folder"
    )
    demo.add_argument("--seed", type=int, default=1, help="task seed")
    demo.add_argument("--gif", action="store_true", help="also write demo.gif")
    demo.add_argument(
        "--fps",
        type=positive,
        default=None,
        help=FPS_HELP + "; demo.gif without it: 10 fps",
    )
    add_force_argument(demo)
    demo.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run the episode into ``--out`` and print what it wrote; 0."""
    from pkm_gym.benchmarks.media.demo import describe, run_demo

    claim_output(args.out, "--out", args.force, folder=True)
    record = run_demo(args.out, args.seed, args.gif, fps=args.fps)
    print(describe(record, args.out))
    return 0
