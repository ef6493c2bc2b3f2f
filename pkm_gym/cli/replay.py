"""``pkm-gym replay``: the logged measurements of episodes fed to a controller, its
actions compared with the logged ones."""

from __future__ import annotations

import argparse
from pathlib import Path

from pkm_gym.cli.arguments import at_least_one
from pkm_gym.cli.outputs import count


def add_parser(commands: argparse._SubParsersAction) -> None:
    """The ``replay`` command and its options."""
    replay = commands.add_parser(
        "replay",
        help="feed the logged measurements of episodes to a controller and compare its "
        "actions with the logged ones",
    )
    replay.add_argument("episodes", type=Path, help="an episodes.jsonl (or its folder)")
    replay.add_argument(
        "--controller", default=None, help="controller spec (default: each episode's own)"
    )
    replay.add_argument("--limit", type=at_least_one, default=None, help="replay at most this many")
    replay.add_argument(
        "--allow-skip",
        action="store_true",
        help="exit 0 even if some episodes cannot be replayed (no step log, privileged "
        "info, an env that cannot be made); they are listed either way",
    )
    replay.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Replay each record and check its outcome fields: status 1 when an action of an
    episode's own controller differs, an outcome field contradicts its log, or an
    episode cannot be replayed (unless ``--allow-skip``)."""
    from pkm_gym.benchmarks.harness.episode import parse_controller
    from pkm_gym.benchmarks.harness.replay import replay_records
    from pkm_gym.benchmarks.records import EPISODES, read_records

    path = args.episodes / EPISODES if args.episodes.is_dir() else args.episodes
    if not path.is_file():
        raise ValueError(f"no episodes file at {path}")
    if args.controller is not None:
        parse_controller(args.controller)  # a bad spec is a usage error, not a skip
    records = read_records(path)
    if not records:
        raise ValueError(f"{path} holds no records")
    replayed = differing = contradicted = skipped = 0
    for result in replay_records(records[: args.limit], args.controller):
        if isinstance(result, str):
            print(result)
            skipped += 1
            continue
        replayed += 1
        differing += not result.same
        contradicted += bool(result.outcome)
        key = f"{result.suite} / seed {result.seed} / {result.controller}"
        first = "" if result.same else f", first differs at step {result.first_difference}"
        print(f"{key}: {result.identical}/{result.steps} actions identical{first}")
        for difference in result.outcome:
            print(f"{key}: the record's {difference}")
    print(
        f"{count(replayed, 'episode')} replayed, {replayed - differing} with every action "
        f"identical, {replayed - contradicted} with the outcome its log gives; {skipped} skipped"
    )
    failed = (differing and args.controller is None) or contradicted
    return 1 if failed or (skipped and not args.allow_skip) else 0
