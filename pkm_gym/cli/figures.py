"""``pkm-gym figures``: the report's figures from these models, each with its check."""

from __future__ import annotations

import argparse
from pathlib import Path

from pkm_gym.cli.arguments import add_force_argument, output_folder
from pkm_gym.cli.outputs import claim_output, count


def add_parser(commands: argparse._SubParsersAction) -> None:
    """The ``figures`` command and its options."""
    figures = commands.add_parser(
        "figures", help="the report's figures from these models, each with its measured check"
    )
    figures.add_argument(
        "--out", type=output_folder, default=Path("docs/figures"), help="output folder"
    )
    figures.add_argument("--quick", action="store_true", help="coarse sampling (a smoke run)")
    add_force_argument(figures)
    figures.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Write the figures into ``--out`` and print whether each check holds; 0."""
    from pkm_gym.benchmarks.figures.reproduce import make_figures

    claim_output(args.out, "--out", args.force, folder=True)
    checks = make_figures(args.out, quick=args.quick)
    for check in checks:
        print(f"{'holds' if check.holds else 'FAILS'}  {check.figure}: {check.measured}")
    held = sum(check.holds for check in checks)
    verb = "holds" if held == 1 else "hold"
    print(f"{held} of {count(len(checks), 'check')} {verb}; wrote {args.out / 'figures.md'}")
    return 0
