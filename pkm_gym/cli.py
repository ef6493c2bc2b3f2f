"""The ``pkm-gym`` command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import pkm_gym  # noqa: F401  (sets the headless GL default before mujoco loads)
from pkm_gym.kinematics import ROBOTS

CAMERAS = ("fixed_cam", "wrist_cam")


def _parse_q(text: str) -> np.ndarray:
    try:
        return np.radians([float(v) for v in text.split(",")])
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--q wants comma-separated joint angles in degrees, got {text!r}"
        ) from None


def _render_model(args: argparse.Namespace) -> int:
    from pkm_gym.model_view import render_model_view

    summary = render_model_view(args.robot, args.camera, args.out, args.q, args.size, args.seed)
    print(summary)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``pkm-gym`` and its subcommands."""
    parser = argparse.ArgumentParser(prog="pkm-gym", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    render = commands.add_parser(
        "render-model",
        help="render an arm from one of its cameras, with the projected markers drawn",
    )
    render.add_argument("--robot", choices=sorted(ROBOTS), default="puma560")
    render.add_argument("--camera", choices=CAMERAS, default="fixed_cam")
    render.add_argument("--out", type=Path, required=True, help="PNG file to write")
    render.add_argument(
        "--q",
        type=_parse_q,
        default=None,
        help="joint angles in degrees, comma-separated (default: a display pose; for "
        "wrist_cam, a seeded configuration that sees every landmark)",
    )
    render.add_argument(
        "--size", type=int, nargs=2, default=(640, 480), metavar=("WIDTH", "HEIGHT")
    )
    render.add_argument(
        "--seed", type=int, default=0, help="seed of the wrist_cam configuration search"
    )
    render.set_defaults(handler=_render_model)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``pkm-gym``; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except ValueError as error:
        parser.error(str(error))
    return 2


if __name__ == "__main__":
    sys.exit(main())
