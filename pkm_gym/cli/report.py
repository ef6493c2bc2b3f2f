"""``pkm-gym report``: a bench folder's summary and plots from its episodes.jsonl."""

from __future__ import annotations

import argparse
from pathlib import Path

from pkm_gym.cli.outputs import count, skip_exit_collection


def add_parser(commands: argparse._SubParsersAction) -> None:
    """The ``report`` command and its argument."""
    report = commands.add_parser(
        "report", help="summary and plots of a bench folder from its episodes.jsonl"
    )
    report.add_argument("folder", type=Path, help="a pkm-gym bench output folder")
    report.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Write the report of the folder's records into it and print its summary; 0."""
    from pkm_gym.benchmarks.analysis.report import write_report
    from pkm_gym.benchmarks.records import EPISODES, read_records

    skip_exit_collection()
    path = args.folder / EPISODES
    if not path.is_file():
        raise ValueError(f"{args.folder} holds no {EPISODES}")
    records = read_records(path)
    if not records:
        raise ValueError(f"{path} holds no records yet")
    write_report(records, args.folder)
    print((args.folder / "summary.md").read_text(), end="")
    print(f"{count(len(records), 'episode')}; wrote the report in {args.folder}")
    return 0
