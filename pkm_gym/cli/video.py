"""``pkm-gym video``: one episode of a controller as an mp4 or GIF file."""

from __future__ import annotations

import argparse

from pkm_gym.cli.arguments import (
    FPS_HELP,
    add_env_arguments,
    add_force_argument,
    add_trust_argument,
    output_file,
    positive,
)
from pkm_gym.cli.outputs import claim_output, count


def add_parser(commands: argparse._SubParsersAction) -> None:
    """The ``video`` command and its options."""
    video = commands.add_parser("video", help="one episode of a controller as mp4 or GIF")
    add_env_arguments(video, seeds=False)
    video.add_argument("--controller", default="pkm", help="controller spec (see bench)")
    video.add_argument("--seed", type=int, default=0, help="task seed")
    video.add_argument("--out", type=output_file, required=True, help="FILE.mp4 or FILE.gif")
    video.add_argument("--fps", type=positive, default=None, help=FPS_HELP)
    add_force_argument(video)
    add_trust_argument(video)
    video.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Record the episode into ``--out`` and print its outcome and the video's length; 0."""
    from pkm_gym.benchmarks.harness.episode import trusted
    from pkm_gym.benchmarks.harness.suites import ad_hoc_suite
    from pkm_gym.benchmarks.media.video_episode import pose_text, record_video

    suite = ad_hoc_suite(args.env, args.env_kwargs or "", str(args.seed))
    spec = trusted(args.controller) if args.trust_model else args.controller
    claim_output(args.out, "--out", args.force, folder=False)
    record = record_video(suite, spec, args.seed, args.out, args.fps)
    outcome = "solved" if record["success"] else f"failed ({record['failure']})"
    video = record["video"]
    pose = record.get("final_position_error_mm"), record.get("final_orientation_error_deg")
    pose_part = f", pose error {pose_text(*pose)}" if None not in pose else ""
    print(
        f"{record['suite']}, {args.controller}, seed {args.seed}: {outcome} in "
        f"{count(record['iterations'], 'iteration')}, final error {record['final_px']:.2f} "
        f"px{pose_part}; wrote {args.out} ({count(video['frames'], 'frame')} at "
        f"{video['fps']:g} fps, {video['seconds']:.1f} s)"
    )
    return 0
