"""``pkm-gym goal-image``: a seeded task's camera frame at its goal (and start) as PNG
files, the images ``servo --goal`` and ``--camera`` take."""

from __future__ import annotations

import argparse
import shlex

from pkm_gym.cli.arguments import add_env_arguments, add_force_argument, output_file
from pkm_gym.cli.outputs import claim_output


def add_parser(commands: argparse._SubParsersAction) -> None:
    """The ``goal-image`` command and its options."""
    goal = commands.add_parser(
        "goal-image",
        help="the task camera's frame of a seeded task at its goal (and start) as PNG "
        "files, without the ghost or overlays: servo --goal and --camera take them",
    )
    add_env_arguments(goal, seeds=False)
    goal.add_argument("--seed", type=int, default=0, help="task seed")
    goal.add_argument("--out", type=output_file, required=True, help="PNG file of the goal")
    goal.add_argument(
        "--start",
        type=output_file,
        default=None,
        help="also a PNG file of the start, e.g. in a folder of its own for servo --camera",
    )
    add_force_argument(goal)
    goal.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Write the frames, then print the goal's markers (px) and a servo command line; 0."""
    from pkm_gym.benchmarks.harness.suites import ad_hoc_suite
    from pkm_gym.hardware.simulated import write_task_frames

    files = [("--out", args.out)] + ([("--start", args.start)] if args.start else [])
    for option, path in files:
        if path.suffix.lower() != ".png":
            raise ValueError(f"{option} must be a .png file (lossless: marker colours kept)")
    if args.start is not None and args.start.resolve() == args.out.resolve():
        raise ValueError("--start and --out name the same file")
    suite = ad_hoc_suite(args.env, args.env_kwargs or "", str(args.seed))
    for option, path in files:
        claim_output(path, option, args.force, folder=False)
    env = suite.make_env()
    try:
        goal_px = write_task_frames(env, args.seed, args.out, args.start)
        joints = env.unwrapped.n_joints
    finally:
        env.close()
    markers = ", ".join(f"({x:.1f}, {y:.1f})" for x, y in goal_px.reshape(-1, 2))
    start = f" and its start to {args.start}" if args.start else ""
    print(f"wrote the goal of {suite.label}, seed {args.seed}, to {args.out}{start}")
    print(f"goal markers (px): {markers}")
    camera = shlex.quote(str(args.start.parent)) if args.start else "FRAMES"
    print(
        f"try: pkm-gym servo --camera {camera} --goal {shlex.quote(str(args.out))} "
        f"--joints {joints} --out DIR"
    )
    return 0
