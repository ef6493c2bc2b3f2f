"""``pkm-gym dataset``: a controller's episodes on one suite as a Minari dataset for
offline RL (``benchmarks/learning/dataset.py``)."""

from __future__ import annotations

import argparse
import shlex
import sys

from pkm_gym.cli.arguments import add_env_arguments
from pkm_gym.cli.outputs import count

DESCRIPTION = (
    "Run a controller on every seeded task of one suite, as bench runs it, and write the "
    "episodes (observations, actions, rewards, terminations, truncations, infos) as the "
    "Minari dataset NAME under MINARI_DATASETS_PATH (default ~/.minari/datasets), episode "
    "by episode: Ctrl-C keeps every finished episode (finish with --resume). Load it with "
    "minari.load_dataset(NAME)."
)


def add_parser(commands: argparse._SubParsersAction) -> None:
    """The ``dataset`` command and its options."""
    dataset = commands.add_parser(
        "dataset",
        help="a controller's episodes on one suite as a Minari dataset for offline RL "
        "(the offline extra)",
        description=DESCRIPTION,
    )
    dataset.add_argument(
        "--suite", help="a shipped suite (smoke, default, vision, heldout, pose) or a FILE.toml"
    )
    dataset.add_argument(
        "--suite-name", default=None, help="the suite of a file that holds several"
    )
    add_env_arguments(dataset, seeds=True)
    dataset.add_argument("--controller", default="pkm", help="controller spec (see bench)")
    dataset.add_argument(
        "--out",
        required=True,
        metavar="NAME",
        help="Minari dataset id, (namespace/)name-vN, e.g. pkm_gym/puma560-3j/pkm-v0",
    )
    again = dataset.add_mutually_exclusive_group()
    again.add_argument(
        "--resume", action="store_true", help="finish the dataset NAME: run the seeds it lacks"
    )
    again.add_argument("--force", action="store_true", help="replace the dataset NAME")
    dataset.add_argument("--quiet", action="store_true", help="no progress bar")
    dataset.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Write the dataset and print what it holds and how to load it; 0, or, stopped by a
    signal, 128 + its number."""
    import signal

    from pkm_gym.benchmarks.harness.suites import ad_hoc_suite, get_suite
    from pkm_gym.benchmarks.learning.dataset import pick_suite, write_dataset
    from pkm_gym.controllers.learning.datasets import datasets_root

    if (args.suite is None) == (args.env is None):
        raise ValueError("give --suite NAME (a suite file) or --env ID (with --seeds)")
    if args.env is None and (args.env_kwargs or args.seeds):
        raise ValueError("--env-kwargs and --seeds go with --env, not --suite")
    if args.suite is not None:
        suite = pick_suite(get_suite(args.suite), args.suite_name, args.suite)
    else:
        suite = ad_hoc_suite(args.env, args.env_kwargs, args.seeds or "0-9")
    result = write_dataset(
        suite, args.controller, args.out, args.force, args.resume, progress=not args.quiet
    )
    if result.stopped_by is not None:
        again = [arg for arg in sys.argv[1:] if arg not in ("--force", "--resume")]
        print(
            f"stopped by {signal.Signals(result.stopped_by).name}: {result.recorded} of "
            f"{count(result.planned, 'episode')} in {args.out} ({result.folder}), each "
            f"finished one kept; finish with: pkm-gym {shlex.join(again)} --resume",
            file=sys.stderr,
        )
        return 128 + result.stopped_by
    recovered = f" ({result.recovered} there before)" if result.recovered else ""
    print(
        f"{count(result.written, 'episode')} ({result.steps} env steps) of {args.controller} "
        f"on {suite.name!r} in {result.wall_s:.0f} s{recovered}; wrote {args.out} in "
        f"{result.folder}: minari.load_dataset({args.out!r}) with MINARI_DATASETS_PATH="
        f"{datasets_root()}"
    )
    return 0
