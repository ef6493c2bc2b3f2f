"""``pkm-gym servo``: a controller on a camera (or video, or image folder) with a dry-run
arm or a UR through ur-rtde, or on an env's tasks through the simulated arm and camera."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from pkm_gym.cli.arguments import add_env_arguments, add_force_argument, output_folder, parse_q
from pkm_gym.cli.outputs import claim_output, count
from pkm_gym.robots import ROBOTS


def _arm_text(text: str) -> str | None:
    """``--arm``: None for dry-run, else the host of ``ur:HOST``."""
    if text == "dry-run":
        return None
    if not text.startswith("ur:"):
        raise argparse.ArgumentTypeError(f"--arm is dry-run or ur:HOST, got {text!r}")
    if not text[3:]:
        raise argparse.ArgumentTypeError("--arm ur:HOST needs the UR controller's host")
    return text[3:]


def add_parser(commands: argparse._SubParsersAction) -> None:
    """The ``servo`` command and its options."""
    servo = commands.add_parser(
        "servo",
        help="a controller on a camera (or video, or image folder) with a dry-run arm, "
        "features drawn over each frame; or, with --env, on an env's tasks through the "
        "simulated arm and camera",
    )
    servo.add_argument("--camera", help="a camera index (0), a video file or a folder of images")
    servo.add_argument(
        "--goal",
        type=Path,
        help="with --camera: an image of the markers at the goal (pkm-gym goal-image "
        "writes a simulated task's)",
    )
    _add_arm_arguments(servo)
    servo.add_argument(
        "--markers", type=int, default=4, help="marker colours tracked with --camera"
    )
    servo.add_argument(
        "--controller", default="pkm", help="controller spec, e.g. pkm[law=gradient]"
    )
    servo.add_argument("--steps", type=int, default=200, help="step budget of an episode")
    servo.add_argument("--success-px", type=float, default=1.0, help="RMS error that ends it, px")
    servo.add_argument(
        "--window",
        action="store_true",
        help="show the frames in a window (needs a display and an OpenCV with a GUI); "
        "otherwise they are written to OUT/frames",
    )
    servo.add_argument(
        "--out",
        type=output_folder,
        required=True,
        help="folder for episodes.jsonl and frames (new or empty)",
    )
    servo.add_argument("--quiet", action="store_true", help="no progress bar")
    add_force_argument(servo)
    add_env_arguments(servo, seeds=True)
    servo.set_defaults(handler=run)


def _add_arm_arguments(servo: argparse.ArgumentParser) -> None:
    """``servo``'s options of the arm that ``--camera`` sees: which, and how it moves."""
    servo.add_argument(
        "--arm",
        type=_arm_text,
        default=None,
        metavar="{dry-run,ur:HOST}",
        help="with --camera: dry-run logs each command and moves nothing; ur:HOST drives "
        "a UR through ur-rtde (the ur extra; docs/hardware.md, Running on a UR5e)",
    )
    servo.add_argument(
        "--robot", choices=sorted(ROBOTS), default=None, help="dry-run arm's limits (puma560)"
    )
    servo.add_argument("--joints", type=int, default=6, help="dry-run arm's controlled joints")
    servo.add_argument(
        "--q",
        type=parse_q,
        default=None,
        help="dry-run arm's joint angles, degrees, comma-separated (default: mid-range)",
    )
    servo.add_argument(
        "--max-step", type=float, default=0.05, help="largest joint move per step, rad"
    )
    servo.add_argument(
        "--speed",
        type=float,
        default=None,
        help="with --arm ur: moveJ speed, rad/s (default 1.05, URScript's; at most 3.14)",
    )
    servo.add_argument(
        "--acceleration",
        type=float,
        default=None,
        help="with --arm ur: moveJ acceleration, rad/s^2 (default 1.4, URScript's; at most 40)",
    )
    servo.add_argument(
        "--span",
        type=float,
        default=30.0,
        help="with --arm ur: each joint stays within SPAN degrees of where it started",
    )


def run(args: argparse.Namespace) -> int:
    """The episodes of ``--env`` on the simulated arm, or one on ``--camera`` with a
    dry-run arm (or a UR: ``_servo_ur``); prints what ran and where its records are."""
    from pkm_gym.benchmarks.analysis.report import summarise
    from pkm_gym.benchmarks.harness.suites import ad_hoc_suite
    from pkm_gym.benchmarks.servo.session import dry_run_arm, simulated_session

    if (args.camera is None) == (args.env is None):
        raise ValueError("give --camera (a real camera with a dry-run arm) or --env (simulated)")
    if args.env is not None and args.arm is not None:
        raise ValueError("--arm ur:HOST drives a real arm, seen by --camera: not with --env")
    if args.steps < 1 or args.success_px <= 0:
        raise ValueError("need --steps >= 1 and --success-px > 0")
    if args.env is not None:
        suite = ad_hoc_suite(args.env, args.env_kwargs or "", args.seeds or "0-9")
        claim_output(args.out, "--out", args.force, folder=True)
        records = simulated_session(suite, args.controller, args.out, args.steps, not args.quiet)
        (row,) = summarise(records)
        print(
            f"{count(row['episodes'], 'episode')} of {args.controller}: "
            f"{row['success_rate']:.0%} solved; records in {args.out / 'episodes.jsonl'}"
        )
    else:
        if args.goal is None:
            raise ValueError("--camera needs --goal, an image of the markers at the goal")
        if args.arm is not None:
            return _servo_ur(args)
        arm = dry_run_arm(args.robot or "puma560", args.joints, args.q, args.max_step)
        claim_output(args.out, "--out", args.force, folder=True)
        _camera_episode(args, arm)
        print(
            f"1 episode of {args.controller} on {args.camera}: the arm did not move: frames "
            f"only; the dry-run arm was sent {count(len(arm.commands), 'command')} (rad, "
            f"in the record); records in {args.out / 'episodes.jsonl'}"
        )
    return 0


def _camera_episode(args: argparse.Namespace, arm: Any) -> dict[str, Any]:
    """``servo --camera``'s one episode on ``arm`` (``benchmarks.servo.session.camera_session``
    with the command's options); its record."""
    from pkm_gym.benchmarks.servo.session import camera_session

    return camera_session(
        args.controller,
        args.camera,
        args.goal,
        arm,
        args.markers,
        args.out,
        args.steps,
        args.success_px,
        args.window,
    )


def _servo_ur(args: argparse.Namespace) -> int:
    """``servo --camera --arm ur:HOST``: one episode on a UR through ur-rtde; status 1
    when the arm stopped (a protective stop, a lost connection, ...)."""
    from pkm_gym.hardware import ur_rtde

    if args.robot not in (None, "ur5e") or args.q is not None:
        raise ValueError(
            "--arm ur:HOST takes the UR5e's limits and the arm's own angles: "
            "no --robot other than ur5e, no --q"
        )
    if not (np.isfinite(args.span) and args.span > 0):
        raise ValueError(f"--span must be a positive angle in degrees, got {args.span}")
    speed = ur_rtde.DEFAULT_SPEED if args.speed is None else args.speed
    acceleration = ur_rtde.DEFAULT_ACCELERATION if args.acceleration is None else args.acceleration
    ur_rtde.check_motion(args.joints, args.max_step, speed, acceleration)
    claim_output(args.out, "--out", args.force, folder=True)
    arm = ur_rtde.connect(
        args.arm, args.joints, args.max_step, speed, acceleration, np.radians(args.span)
    )
    try:
        record = _camera_episode(args, arm)
    finally:
        arm.close()
    outcome = "solved" if record["success"] else record["failure"]
    print(
        f"1 episode of {args.controller} on {args.camera} with the UR at {args.arm}: "
        f"{outcome} after {count(record['iterations'], 'step')}; records in "
        f"{args.out / 'episodes.jsonl'}"
    )
    if record["arm_stop"] is None:
        return 0
    print(
        f"the arm stopped ({record['failure']}: {record['arm_stop']['detail']}) and was sent "
        "nothing more: clear the stop on the teach pendant before another run",
        file=sys.stderr,
    )
    return 1
