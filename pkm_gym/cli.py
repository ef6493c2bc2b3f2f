"""The ``pkm-gym`` command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import pkm_gym  # noqa: F401  (sets the headless GL default before mujoco loads)
from pkm_gym.robots import ROBOTS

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


DEFAULT_CONTROLLERS = "pkm,pkm[law=gradient],broyden,ibvs-exact,ibvs-goal"


def _demo(args: argparse.Namespace) -> int:
    from pkm_gym.benchmarks.demo import describe, run_demo

    record = run_demo(args.out, args.seed, args.gif)
    print(describe(record, args.out))
    return 0


def _suites(args: argparse.Namespace) -> list:
    from pkm_gym.benchmarks.suites import ad_hoc_suite, get_suite

    if (args.suite is None) == (args.env is None):
        raise ValueError("give either --suite NAME or --env ID (with --seeds)")
    if args.suite is not None:
        if args.env_kwargs or args.seeds:
            raise ValueError("--env-kwargs and --seeds go with --env, not --suite")
        return get_suite(args.suite)
    return [ad_hoc_suite(args.env, args.env_kwargs or "", args.seeds or "0-9")]


def _bench(args: argparse.Namespace) -> int:
    import time

    from pkm_gym.benchmarks.episode import split_controller_list
    from pkm_gym.benchmarks.harness import run_benchmark, write_episodes, write_run_info
    from pkm_gym.benchmarks.report import write_report

    suites = _suites(args)
    specs = split_controller_list(args.controllers)
    if not specs:
        raise ValueError("--controllers is empty")
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    records = run_benchmark(suites, specs, args.workers, progress=not args.quiet)
    wall_s = time.perf_counter() - start
    write_episodes(records, args.out / "episodes.jsonl")
    write_report(records, args.out)
    write_run_info(args.out / "run.json", suites, specs, args.workers or 0, wall_s)
    print((args.out / "summary.md").read_text(), end="")
    print(f"{len(records)} episodes in {wall_s:.0f} s; wrote {args.out}")
    return 0


def _train(args: argparse.Namespace) -> int:
    import json

    from pkm_gym.benchmarks.suites import ad_hoc_suite
    from pkm_gym.controllers.training import train

    suite = ad_hoc_suite(args.env, args.env_kwargs or "", "0")
    result = train(
        args.algo,
        suite.env_id,
        suite.env_kwargs,
        args.steps,
        args.out,
        seed=args.seed,
        max_wall_s=args.max_wall_s,
        progress=not args.quiet,
    )
    print(json.dumps({k: str(v) for k, v in vars(result).items()}, indent=2))
    return 0


def _video(args: argparse.Namespace) -> int:
    from pkm_gym.benchmarks.suites import ad_hoc_suite
    from pkm_gym.benchmarks.video_episode import record_video

    suite = ad_hoc_suite(args.env, args.env_kwargs or "", str(args.seed))
    record = record_video(suite, args.controller, args.seed, args.out, args.fps)
    outcome = "solved" if record["success"] else f"failed ({record['failure']})"
    print(
        f"{record['suite']}, {args.controller}, seed {args.seed}: {outcome} in "
        f"{record['iterations']} iterations, final error {record['final_px']:.2f} px; "
        f"wrote {args.out}"
    )
    return 0


def _perf(args: argparse.Namespace) -> int:
    from pkm_gym.benchmarks.perf import run_perf, table

    result = run_perf(args.out, args.quick, progress=not args.quiet)
    print(table(result), end="")
    print(f"{result['machine']}; wrote {args.out}")
    return 0


def _figures(args: argparse.Namespace) -> int:
    from pkm_gym.benchmarks.figures import make_figures

    checks = make_figures(args.out, quick=args.quick)
    for check in checks:
        print(f"{'holds' if check.holds else 'FAILS'}  {check.figure}: {check.measured}")
    held = sum(check.holds for check in checks)
    print(f"{held} of {len(checks)} checks hold; wrote {args.out / 'figures.md'}")
    return 0


def _add_env_arguments(parser: argparse.ArgumentParser, seeds: bool) -> None:
    parser.add_argument(
        "--env", required=not seeds, help="env id, e.g. pkm_gym/Puma560EyeToHand-v0"
    )
    parser.add_argument(
        "--env-kwargs", default="", help="env kwargs as JSON, e.g. '{\"n_joints\": 3}'"
    )
    if seeds:
        parser.add_argument("--seeds", help="seeds: 0-99, or 1,5,9 (default 0-9)")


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

    demo = commands.add_parser(
        "demo",
        help="one PKM episode on the 6-joint PUMA 560 (fixed camera): video and plots",
    )
    demo.add_argument("--out", type=Path, default=Path("pkm-gym-demo"), help="output folder")
    demo.add_argument("--seed", type=int, default=1, help="task seed")
    demo.add_argument("--gif", action="store_true", help="also write demo.gif")
    demo.set_defaults(handler=_demo)

    bench = commands.add_parser(
        "bench", help="score controllers on seeded tasks: table, plots, episodes.jsonl"
    )
    bench.add_argument("--suite", help="a named suite: smoke, default")
    _add_env_arguments(bench, seeds=True)
    bench.add_argument(
        "--controllers",
        default=DEFAULT_CONTROLLERS,
        help="comma-separated: pkm, broyden, ibvs-exact, ibvs-goal, sb3:PATH_OR_NAME, "
        f"with parameters as pkm[law=gradient,gain=0.5] (default {DEFAULT_CONTROLLERS})",
    )
    bench.add_argument("--out", type=Path, required=True, help="output folder")
    bench.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    bench.add_argument("--quiet", action="store_true", help="no progress bar")
    bench.set_defaults(handler=_bench)

    train = commands.add_parser("train", help="train a stable-baselines3 policy on an env")
    train.add_argument("--algo", choices=("sac", "ppo"), required=True)
    _add_env_arguments(train, seeds=False)
    train.add_argument("--steps", type=int, required=True, help="env steps to train for")
    train.add_argument("--out", type=Path, required=True, help="output folder")
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--max-wall-s", type=float, default=None, help="stop after this long")
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.set_defaults(handler=_train)

    video = commands.add_parser("video", help="one episode of a controller as mp4 or GIF")
    _add_env_arguments(video, seeds=False)
    video.add_argument("--controller", default="pkm", help="controller spec (see bench)")
    video.add_argument("--seed", type=int, default=0, help="task seed")
    video.add_argument("--out", type=Path, required=True, help="FILE.mp4 or FILE.gif")
    video.add_argument("--fps", type=float, default=None, help="default: the env's")
    video.set_defaults(handler=_video)

    perf = commands.add_parser("perf", help="throughput side by side: env, bare loop, Reacher")
    perf.add_argument("--out", type=Path, default=Path("perf.json"), help="JSON file to write")
    perf.add_argument("--quick", action="store_true", help="few steps (a smoke run)")
    perf.add_argument("--quiet", action="store_true", help="no progress bar")
    perf.set_defaults(handler=_perf)

    figures = commands.add_parser(
        "figures", help="the report's figures from these models, each with its measured check"
    )
    figures.add_argument("--out", type=Path, default=Path("docs/figures"), help="output folder")
    figures.add_argument("--quick", action="store_true", help="coarse sampling (a smoke run)")
    figures.set_defaults(handler=_figures)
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
