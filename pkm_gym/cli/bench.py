"""``pkm-gym bench``: controllers scored on seeded tasks into a run folder (table,
plots, episodes.jsonl), resumable."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from pkm_gym.cli.arguments import (
    add_env_arguments,
    add_trust_argument,
    at_least_one,
    output_file,
    output_folder,
)
from pkm_gym.cli.outputs import claim_output, count, skip_exit_collection

if TYPE_CHECKING:
    from pkm_gym.benchmarks.harness.suites import Suite

DEFAULT_CONTROLLERS = "pkm,pkm[law=gradient],broyden,ibvs-exact,ibvs-goal"


def add_parser(commands: argparse._SubParsersAction) -> None:
    """The ``bench`` command and its options."""
    bench = commands.add_parser(
        "bench",
        help="score controllers on seeded tasks: table, plots, episodes.jsonl",
        description="Score controllers on seeded tasks. Each episode is appended to "
        "DIR/episodes.jsonl as it finishes; Ctrl-C keeps what finished (resume with "
        "--resume DIR). Defaults for --workers, --out, --backend and --address come from "
        "the [bench] table of pkm-gym.toml in the working directory, or of --config FILE.",
    )
    bench.add_argument(
        "--suite",
        help="a shipped suite (smoke, default, vision, heldout, pose) or a FILE.toml of suites",
    )
    add_env_arguments(bench, seeds=True)
    bench.add_argument(
        "--controllers",
        default=None,
        help="comma-separated: pkm, broyden, ibvs-exact, ibvs-goal, sb3:PATH_OR_NAME, "
        "with parameters as pkm[law=gradient,gain=0.5]; replaces each suite's list "
        f"(default: the suite file's; with --env, {DEFAULT_CONTROLLERS})",
    )
    bench.add_argument(
        "--out", type=output_folder, default=None, help="output folder (new or empty)"
    )
    again = bench.add_mutually_exclusive_group()
    again.add_argument(
        "--resume",
        type=Path,
        nargs="?",
        const=True,
        metavar="DIR",
        help="finish the run in DIR (or in --out): run only the episodes it lacks "
        "(with its own suites unless --suite or --env is given)",
    )
    again.add_argument("--force", action="store_true", help="replace the previous run in --out")
    _add_run_arguments(bench)
    add_trust_argument(bench)
    bench.set_defaults(handler=run)


def _add_run_arguments(bench: argparse.ArgumentParser) -> None:
    """``bench``'s options of how the episodes run and what else the run writes."""
    bench.add_argument(
        "--workers", type=at_least_one, default=None, help="local processes (default: cores)"
    )
    bench.add_argument(
        "--backend", choices=("local", "ray"), default=None, help="local (default) or ray"
    )
    bench.add_argument("--address", default=None, help="Ray cluster address (default: a local Ray)")
    bench.add_argument(
        "--config", type=Path, default=None, help="preferences file (default: ./pkm-gym.toml)"
    )
    bench.add_argument(
        "--batch-policies",
        action="store_true",
        help="score learned policies (sb3:) on each suite's tasks in one native vector env "
        "(same records, faster; not for image features or position control)",
    )
    bench.add_argument("--quiet", action="store_true", help="no progress bar")
    bench.add_argument(
        "--rerun",
        type=output_file,
        default=None,
        metavar="FILE.rrd",
        help="also write the run's episodes to a Rerun recording (the rerun extra): the "
        "task camera's frame, features, error, joint angles and Jacobian estimates at "
        "every step (about 40 kB a step)",
    )


def run(args: argparse.Namespace) -> int:
    """Run (or finish) the bench run and print its summary; 0, or, stopped by a signal,
    128 + its number."""
    import os
    import signal

    from pkm_gym.benchmarks.harness.local_pool import start_fork_server
    from pkm_gym.benchmarks.harness.preferences import load_preferences
    from pkm_gym.benchmarks.harness.run_folder import holds_run

    skip_exit_collection()
    if args.rerun is not None:
        _claim_rerun(args.rerun, args.force, "pkm-gym bench --rerun")
    preferences = load_preferences(args.config)
    folder, resume = _bench_folder(args, preferences.out)
    if not resume and holds_run(folder):  # a user's own folder is refused by bench itself
        claim_output(folder, "--out", args.force, folder=True, run=True)
    backend = args.backend or preferences.backend or "local"
    if backend == "local" and (args.workers or preferences.workers or os.cpu_count() or 1) > 1:
        start_fork_server()  # the workers' imports, beside this process's own below
    from pkm_gym.benchmarks.harness.harness import BACKENDS
    from pkm_gym.benchmarks.harness.session import bench

    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    address = args.address or preferences.address
    if address is not None and backend != "ray":
        raise ValueError("--address goes with --backend ray")
    if backend == "ray":
        from pkm_gym.benchmarks.harness.ray_backend import import_ray

        import_ray()
    suites = _without_missing_policies(_suites(args, folder if resume else None))
    if args.trust_model:
        suites = [_trusting(suite) for suite in suites]
    result = bench(
        folder,
        suites,
        resume=resume,
        force=args.force,
        workers=args.workers or preferences.workers,
        backend=backend,
        address=address,
        progress=not args.quiet,
        batch_policies=args.batch_policies,
    )
    if result.stopped_by is not None:
        print(
            f"stopped by {signal.Signals(result.stopped_by).name}: {result.recorded} of "
            f"{count(result.planned, 'episode')} recorded in {folder}; resume with: "
            f"pkm-gym bench --resume {shlex.quote(str(folder))}",
            file=sys.stderr,
        )
        return 128 + result.stopped_by
    print((folder / "summary.md").read_text(), end="")
    recovered = f" ({result.recovered} recorded before)" if result.recovered else ""
    print(f"{count(result.ran, 'episode')} in {result.wall_s:.0f} s{recovered}; wrote {folder}")
    if args.rerun is not None:
        _write_rerun(folder, suites, args.rerun)
    return 0


def _write_rerun(folder: Path, suites: list, path: Path) -> None:
    """The episodes of ``suites`` in the run folder as a Rerun recording at ``path``."""
    from pkm_gym.benchmarks.records import EPISODES, read_records
    from pkm_gym.viewer.recording import record_episodes

    names = {suite.name for suite in suites}
    records = [r for r in read_records(folder / EPISODES) if r["suite"] in names]
    print(f"wrote {path} ({count(record_episodes(records, path), 'episode')})")


def _claim_rerun(path: Path, force: bool, command: str) -> None:
    """A Rerun recording to write at ``path``: the rerun extra installed, a ``.rrd``
    name, the output rule of every command (``claim_output``)."""
    from pkm_gym.extras import require_extra

    require_extra("rerun", command)
    if path.suffix != ".rrd":
        raise ValueError(f"--rerun must name a .rrd file, got {path}")
    claim_output(path, "--rerun", force, folder=False)


def _bench_folder(args: argparse.Namespace, default: Path | None) -> tuple[Path, bool]:
    """The run folder and whether to resume it: ``--resume DIR``, or ``--out DIR`` (or
    the preferences' folder) with a bare ``--resume``."""
    resume = args.resume if isinstance(args.resume, Path) else None
    if resume is not None and args.out is not None and args.out != resume:
        raise ValueError("--out and --resume name different folders")
    folder = resume or args.out or default
    if folder is None:
        raise ValueError("give --out DIR (or out in the [bench] table of pkm-gym.toml)")
    return folder, args.resume is not None


def _suites(args: argparse.Namespace, resume: Path | None) -> list:
    """The suites named on the command line, or those of the run being resumed; with
    ``--controllers`` replacing each suite's common controllers."""
    from dataclasses import replace

    from pkm_gym.benchmarks.harness.episode import split_controller_list
    from pkm_gym.benchmarks.harness.run_folder import run_suites
    from pkm_gym.benchmarks.harness.suites import ad_hoc_suite, get_suite

    if args.suite is not None and args.env is not None:
        raise ValueError("give either --suite NAME or --env ID (with --seeds), not both")
    if args.env is None and (args.env_kwargs or args.seeds):
        raise ValueError("--env-kwargs and --seeds go with --env, not --suite")
    if args.suite is not None:
        suites = get_suite(args.suite)
    elif args.env is not None:
        default = tuple(split_controller_list(DEFAULT_CONTROLLERS))
        suites = [ad_hoc_suite(args.env, args.env_kwargs, args.seeds or "0-9", default)]
    elif resume is not None:
        suites = run_suites(resume)
    else:
        raise ValueError("give --suite NAME, --env ID (with --seeds) or --resume DIR")
    if args.controllers is None:
        return suites
    specs = tuple(split_controller_list(args.controllers))
    if not specs:
        raise ValueError("--controllers is empty")
    return [replace(suite, controllers=specs) for suite in suites]


def _without_missing_policies(suites: list) -> list:
    """``suites`` as they are, or, without the rl extra, without the learned policies a
    suite lists for itself (``extra_controllers``), saying so in one line; policies named
    with ``--controllers`` still fail, naming the extra."""
    from dataclasses import replace

    from pkm_gym.extras import EXTRAS, has_extra

    if has_extra("rl"):
        return suites
    kept, skipped = [], set()
    for suite in suites:
        extra = tuple(spec for spec in suite.extra_controllers if not spec.startswith("sb3:"))
        skipped |= set(suite.extra_controllers) - set(extra)
        kept.append(replace(suite, extra_controllers=extra))
    if skipped:
        print(
            f"skipping {', '.join(sorted(skipped))}: learned policies need the rl extra: "
            f"{EXTRAS['rl'][1]}",
            file=sys.stderr,
        )
    return kept


def _trusting(suite: Suite) -> Suite:
    """``suite`` with its stable-baselines3 models given by path allowed to unpickle."""
    from dataclasses import replace

    from pkm_gym.benchmarks.harness.episode import trusted

    return replace(
        suite,
        controllers=tuple(map(trusted, suite.controllers)),
        extra_controllers=tuple(map(trusted, suite.extra_controllers)),
    )
