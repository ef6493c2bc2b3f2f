"""``pkm-gym render-model``: an arm from one of its cameras, the projected markers drawn."""

from __future__ import annotations

import argparse

from pkm_gym.cli.arguments import add_force_argument, output_file, parse_q
from pkm_gym.cli.outputs import claim_output
from pkm_gym.robots import ROBOTS

CAMERAS = ("eye_to_hand", "eye_in_hand", "fixed_cam", "wrist_cam")  # the MJCF names too


def add_parser(commands: argparse._SubParsersAction) -> None:
    """The ``render-model`` command and its options."""
    render = commands.add_parser(
        "render-model",
        help="render an arm from one of its cameras, with the projected markers drawn",
    )
    render.add_argument("--robot", choices=sorted(ROBOTS), default="puma560", help="the arm")
    render.add_argument(
        "--camera",
        choices=CAMERAS,
        default="eye_to_hand",
        help="eye_to_hand (the fixed camera) or eye_in_hand (the wrist camera)",
    )
    render.add_argument("--out", type=output_file, required=True, help="PNG file to write")
    render.add_argument(
        "--q",
        type=parse_q,
        default=None,
        help="joint angles in degrees, comma-separated (default: a display pose; for "
        "eye_in_hand, a seeded configuration that sees every landmark)",
    )
    render.add_argument(
        "--size",
        type=int,
        nargs=2,
        default=(640, 480),
        metavar=("WIDTH", "HEIGHT"),
        help="image size in pixels",
    )
    render.add_argument(
        "--seed", type=int, default=0, help="seed of the eye_in_hand configuration search"
    )
    add_force_argument(render)
    render.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Render the view into ``--out`` and print its summary; 0."""
    from pkm_gym.model_view import render_model_view

    claim_output(args.out, "--out", args.force, folder=False)
    summary = render_model_view(args.robot, args.camera, args.out, args.q, args.size, args.seed)
    print(summary)
    return 0
