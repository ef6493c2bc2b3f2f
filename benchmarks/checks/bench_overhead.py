"""The fixed cost of a ``pkm-gym bench`` run: seconds from the command to the first
record in ``episodes.jsonl`` (imports, checks, pool start, the first episode) and from
the last record to the process's exit (the report). Runs are interleaved over the
worker counts (and, with ``--against``, over another version) so that load on the
machine hits each alike; it prints each run and the median and range of each case.

    python -m pkm_gym.benchmarks.checks.bench_overhead --workers 1 2 --repeats 3

Another version to compare with, e.g. a commit checked out in /tmp/old_tree, installed
beside this one: ``pip install --no-deps --no-build-isolation --target /tmp/old_pkg
/tmp/old_tree``, then ``--against /tmp/old_pkg``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

#: The run measured (with ``--seeds``): two controllers on seeded 3-joint PUMA tasks.
BENCH_ARGS = (
    "--env",
    "pkm_gym/Puma560EyeToHand-v0",
    "--env-kwargs",
    json.dumps({"n_joints": 3}),
    "--controllers",
    "pkm,ibvs-exact",
    "--quiet",
)
#: Its seeds: forty episodes.
SEEDS = "0-19"
#: Seconds between looks at ``episodes.jsonl``.
POLL_S = 0.002


@dataclass(frozen=True)
class Overhead:
    """One run's times (s): command to first record (``start_s``), first to last record
    (``episodes_s``), last record to exit (``end_s``), and its whole ``wall_s``."""

    start_s: float
    episodes_s: float
    end_s: float
    wall_s: float


def _lines(path: Path) -> int:
    """The lines (records) ``path`` holds so far, 0 before it exists."""
    try:
        return path.read_bytes().count(b"\n")
    except FileNotFoundError:
        return 0


def bench_command() -> list[str]:
    """``pkm-gym`` beside this Python (the console script users run), or ``python -m
    pkm_gym.cli`` where there is none."""
    script = Path(sys.executable).with_name("pkm-gym")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "pkm_gym.cli"]


def measure(workers: int, pythonpath: str | None = None, seeds: str = SEEDS) -> Overhead:
    """Run ``pkm-gym bench`` (``BENCH_ARGS`` on ``seeds``) with ``workers`` into a new
    folder, watching its ``episodes.jsonl`` every ``POLL_S``; ``pythonpath`` first on
    PYTHONPATH runs the ``pkm_gym`` package found there instead of this one.
    RuntimeError if the run fails."""
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [pythonpath, env.get("PYTHONPATH")]))
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "run"
        command = [*bench_command(), "bench", *BENCH_ARGS, "--seeds", seeds, "--out", str(out)]
        command += ["--workers", str(workers)]
        episodes, errors = out / "episodes.jsonl", Path(scratch) / "stderr"
        with errors.open("wb") as stderr:
            start = time.perf_counter()
            process = subprocess.Popen(
                command, env=env, cwd=scratch, stdout=subprocess.DEVNULL, stderr=stderr
            )
        first = last = None
        seen = 0
        while process.poll() is None:
            count = _lines(episodes)
            if count > seen:
                now = time.perf_counter()
                first, last, seen = first or now, now, count
            time.sleep(POLL_S)
        end = time.perf_counter()
        if process.returncode != 0 or first is None or last is None:
            raise RuntimeError(
                f"{' '.join(command)} failed ({process.returncode}): {errors.read_text()}"
            )
        return Overhead(first - start, last - first, end - last, end - start)


def _figure(values: list[float]) -> str:
    """Median and range (s) of ``values``."""
    return f"{statistics.median(values):.2f} s ({min(values):.2f}-{max(values):.2f})"


def main(argv: list[str] | None = None) -> None:
    """Measure ``--repeats`` runs of each case and print them, then each case's median
    and range (s) and the load average before and after."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seeds", default=SEEDS, help=f"the run's seeds (default {SEEDS})")
    parser.add_argument(
        "--against",
        metavar="DIR",
        help="also time the pkm_gym package installed in DIR (put first on PYTHONPATH), "
        "alternating with this one",
    )
    args = parser.parse_args(argv)
    trees: list[tuple[str, str | None]] = [("this", None)]
    if args.against:
        trees.append((args.against, args.against))
    results: dict[tuple[str, int], list[Overhead]] = {}
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for repeat in range(args.repeats):
        for workers in args.workers:
            for label, path in trees:
                run = measure(workers, path, args.seeds)
                results.setdefault((label, workers), []).append(run)
                print(
                    f"run {repeat + 1} {label} workers={workers}: start {run.start_s:.2f} s, "
                    f"episodes {run.episodes_s:.2f} s, end {run.end_s:.2f} s, "
                    f"wall {run.wall_s:.2f} s",
                    flush=True,
                )
    print(f"load average {os.getloadavg()[0]:.1f}; median (range) of {args.repeats} runs:")
    for (label, workers), runs in results.items():
        print(
            f"{label} workers={workers}: start {_figure([r.start_s for r in runs])}, "
            f"end {_figure([r.end_s for r in runs])}, "
            f"episodes {_figure([r.episodes_s for r in runs])}, "
            f"wall {_figure([r.wall_s for r in runs])}"
        )


if __name__ == "__main__":
    main()
