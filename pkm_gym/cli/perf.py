"""``pkm-gym perf``: throughput side by side (env, bare loop, Reacher) into a JSON file."""

from __future__ import annotations

import argparse
from pathlib import Path

from pkm_gym.cli.arguments import add_force_argument, at_least_one, output_file
from pkm_gym.cli.outputs import claim_output


def add_parser(commands: argparse._SubParsersAction) -> None:
    """The ``perf`` command and its options."""
    perf = commands.add_parser("perf", help="throughput side by side: env, bare loop, Reacher")
    perf.add_argument(
        "--out", type=output_file, default=Path("perf.json"), help="JSON file to write"
    )
    perf.add_argument("--quick", action="store_true", help="few steps (a smoke run)")
    perf.add_argument("--quiet", action="store_true", help="no progress bar")
    perf.add_argument(
        "--case",
        action="append",
        metavar="NAME",
        help="run only this case (repeatable; the names are the JSON's, e.g. "
        "native_1024_staggered, reacher)",
    )
    perf.add_argument(
        "--repeats", type=at_least_one, help="interleaved rounds (default 5; --quick 2)"
    )
    add_force_argument(perf)
    perf.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Measure the cases into ``--out`` and print their table; 0."""
    from pkm_gym.benchmarks.checks.perf import run_perf, table

    claim_output(args.out, "--out", args.force, folder=False)
    result = run_perf(
        args.out, args.quick, progress=not args.quiet, only=args.case, repeats=args.repeats
    )
    print(table(result), end="")
    print(f"{result['machine']}; wrote {args.out}")
    return 0
